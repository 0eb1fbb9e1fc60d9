"""The page's recording controls: task, Record, Stop & save, Discard, and the status
(episode counter, elapsed time, frames dropped from the recording).

Every viewer gets its own set (viser's per-client GUI, built inside the shared *Record*
folder by :class:`app.ui.page.viewers.Viewers`), drawn disabled unless that viewer holds
control, so a viewer learns it may not record before pressing anything. A press that
still arrives from a viewer without control (a race with a release) is refused twice:
:class:`app.security.viser_gate.ViserGate` keeps it from any callback, and each press is a
:class:`~app.seam.commands.Record` through ``TeleopSession.apply``, whose rules ask again.
"""

from __future__ import annotations

from contextlib import AbstractContextManager
from dataclasses import dataclass

import viser

from app.errors import ConfigError, HandsFreeError, NotInControlError
from app.seam.commands import PageViewer, Record
from app.security.page_text import md_text
from app.teleop.session import TeleopSession
from app.ui.page.panel import PageSnapshot


@dataclass(frozen=True)
class RecordView:
    """What every viewer's Record folder shows, from the recorder's status.

    text: the status (Markdown); recording: an episode is being recorded;
    buttons: the task and buttons are shown (an episode dataset; MCAP only: the status
        alone).
    """

    text: str
    recording: bool
    buttons: bool


@dataclass(frozen=True)
class RecordEnabled:
    """Which of one viewer's recording widgets it may use: the task field, Record, and
    Stop & save / Discard."""

    task: bool
    record: bool
    stop: bool


def record_enabled(view: RecordView, in_control: bool) -> RecordEnabled:
    """The widgets enabled for a viewer (``in_control``: it holds control) while the
    recorder shows ``view``: nothing without control; Record when not recording, Stop &
    save and Discard while recording."""
    return RecordEnabled(task=in_control, record=in_control and not view.recording,
                         stop=in_control and view.recording)


class RecordControls:
    """One viewer's recording widgets, built in the current GUI container.

    gui: that viewer's GUI (``client.gui``); client_id: the viewer; panel: the shared
    recording logic.
    """

    def __init__(self, gui, client_id: int, panel: RecordPanel) -> None:
        self.client_id = client_id
        self._panel = panel
        view = panel.view
        visible = view.buttons
        self.task = gui.add_text("Task", initial_value="", visible=visible, disabled=True,
                                 hint="What you demonstrate, e.g. 'pick the red cube'")
        self.record = gui.add_button("Record", icon=viser.Icon.PLAYER_RECORD, visible=visible,
                                     disabled=True)
        self.stop = gui.add_button("Stop & save", icon=viser.Icon.DEVICE_FLOPPY,
                                   visible=visible, disabled=True)
        self.discard = gui.add_button("Discard", icon=viser.Icon.TRASH, visible=visible,
                                      disabled=True)
        self.status = gui.add_markdown(view.text)
        self._shown_text = view.text
        self._enabled = RecordEnabled(False, False, False)
        self.record.on_click(lambda e: panel.act(e, "start", self.task.value))
        self.stop.on_click(lambda e: panel.act(e, "stop"))
        self.discard.on_click(lambda e: panel.act(e, "discard"))
        self.show()

    def refresh(self, page: PageSnapshot) -> None:
        """Follow the panel's status (read once a tick for every viewer)."""
        self.show()

    def show(self) -> None:
        """Show the panel's status; enable what this viewer may use (sends only changes)."""
        view = self._panel.view
        if view.text != self._shown_text:
            self.status.content = view.text
            self._shown_text = view.text
        enabled = record_enabled(view, self._panel.may(self.client_id))
        if enabled != self._enabled:
            self.task.disabled = not enabled.task
            self.record.disabled = not enabled.record
            self.stop.disabled = self.discard.disabled = not enabled.stop
            self._enabled = enabled


class RecordPanel:
    """The page's panel of recording controls: the logic shared by every viewer's
    :class:`RecordControls`, built in ``container``.

    session: the session with its episode recorder (``--dataset`` / ``--mcap``), which the
        presses go to (``TeleopSession.apply``).
    container: where each viewer's widgets go (the shared *Record* folder).
    """

    def __init__(self, session: TeleopSession, container: AbstractContextManager) -> None:
        recorder = session.episode_recorder
        if recorder is None:
            raise ConfigError("the Record folder needs the episode recorder: start the "
                              "session with --dataset or --mcap first")
        self._session = session
        self._recorder = recorder
        self._container = container
        self._mcap = "" if recorder.mcap is None else f"Session → {md_text(recorder.mcap.path)}. "
        self.view = record_view(recorder, self._mcap)

    def build(self, client: viser.ClientHandle) -> RecordControls:
        """Viewer ``client``'s widgets, in the Record folder."""
        with self._container:
            return RecordControls(client.gui, client.client_id, self)

    def may(self, client_id: int | None) -> bool:
        """Whether viewer ``client_id`` may record now."""
        return self._session.rules.may(PageViewer(client_id))

    def act(self, event: viser.GuiEvent, action: str, task: str = "") -> None:
        """Run ``action`` (``start`` with ``task``, ``stop``, ``discard``) for the viewer
        that pressed it, when it holds control."""
        if not self.may(event.client_id):
            self._notify(event, "View only", "Take control to record episodes.")
            return
        try:
            self._session.apply(Record(action, task if action == "start" else ""),
                                PageViewer(event.client_id))
        except NotInControlError:          # control went meanwhile
            self._notify(event, "View only", "Take control to record episodes.")
            return
        except HandsFreeError as exc:
            self._notify(event, "Recording", str(exc))
        self.view = record_view(self._recorder, self._mcap)

    @staticmethod
    def _notify(event: viser.GuiEvent, title: str, body: str) -> None:
        if event.client is not None:
            event.client.add_notification(title, body, auto_close_seconds=4.0, color="red")

    def refresh(self, page: PageSnapshot) -> None:
        """Read the recorder's status into :attr:`view` (before the viewers' parts)."""
        self.view = record_view(self._recorder, self._mcap)


def record_view(recorder, mcap: str = "") -> RecordView:
    """What the Record folder shows for ``recorder``'s status (``mcap``: the line naming
    the session's MCAP file, or "")."""
    s = recorder.status
    episodes = recorder.dataset is not None
    if s.recording:
        text = mcap + (f"**● Recording episode {s.episode_index}** "
                       f"({s.elapsed_s():.1f} s, {s.frames} frames): {md_text(s.task)}")
    elif not episodes:
        text = mcap
    else:
        text = f"Not recording. Episodes saved this session: {s.saved}"
        if s.failed:
            text += f"; **{s.failed} lost to a failed save**"
    if s.dropped:
        text += (f"\n\n**{s.dropped} frames dropped from the recording** (the writer fell "
                 "behind; the robot was not slowed)")
    if s.last_error:
        text += f"\n\n{md_text(s.last_error)}"
    return RecordView(text, bool(s.recording), episodes)
