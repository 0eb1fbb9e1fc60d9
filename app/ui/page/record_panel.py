"""The page's recording controls: task, Record, Stop & save, Discard, and the status
(episode counter, elapsed time, frames dropped from the recording).

Every viewer gets its own set (viser's per-client GUI, built inside the shared *Record*
folder by :class:`app.ui.page.viewers.Viewers`), drawn disabled unless that viewer holds
control, so a viewer learns it may not record before pressing anything. A press that
still arrives from a viewer without control (a race with a release) is refused twice:
:class:`app.security.viser_gate.ViserGate` keeps it from any callback, and each callback
asks the same :class:`~app.security.gate.ControlGate` again.
"""

from __future__ import annotations

from dataclasses import dataclass

import viser

from app.errors import HandsFreeError
from app.record.commands import apply_record_command
from app.security.gate import COMMAND, ControlGate
from app.security.page_text import md_text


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
        self.refresh()

    def refresh(self) -> None:
        """Show the panel's status; enable what this viewer may use (sends only changes)."""
        view = self._panel.view
        if view.text != self._shown_text:
            self.status.content = view.text
            self._shown_text = view.text
        enabled = record_enabled(view, self._panel.gate.viewer_may(self.client_id, COMMAND))
        if enabled != self._enabled:
            self.task.disabled = not enabled.task
            self.record.disabled = not enabled.record
            self.stop.disabled = self.discard.disabled = not enabled.stop
            self._enabled = enabled


class RecordPanel:
    """The recording logic shared by every viewer's :class:`RecordControls`.

    recorder: the episode recorder (``app.record.Recorder``); gate: who may record.
    """

    def __init__(self, recorder, gate: ControlGate) -> None:
        self._recorder = recorder
        self.gate = gate
        self._mcap = "" if recorder.mcap is None else f"Session → {md_text(recorder.mcap.path)}. "
        self.view = self._view()

    def controls(self, client: viser.ClientHandle) -> RecordControls:
        """Viewer ``client``'s widgets, built in the current GUI container."""
        return RecordControls(client.gui, client.client_id, self)

    def act(self, event: viser.GuiEvent, action: str, task: str = "") -> None:
        """Run ``action`` (``start`` with ``task``, ``stop``, ``discard``) for the viewer
        that pressed it, when it holds control."""
        if not self.gate.viewer_may(event.client_id, COMMAND):
            self._notify(event, "View only", "Take control to record episodes.")
            return
        body = {"action": action, **({"task": task} if action == "start" else {})}
        try:
            apply_record_command(self._recorder, body)
        except HandsFreeError as exc:
            self._notify(event, "Recording", str(exc))
        self.refresh()

    @staticmethod
    def _notify(event: viser.GuiEvent, title: str, body: str) -> None:
        if event.client is not None:
            event.client.add_notification(title, body, auto_close_seconds=4.0, color="red")

    def refresh(self) -> None:
        """Read the recorder's status into :attr:`view` (call from the UI loop, before
        the viewers' refresh)."""
        self.view = self._view()

    def _view(self) -> RecordView:
        s = self._recorder.status
        episodes = self._recorder.dataset is not None
        if s.recording:
            text = self._mcap + (f"**● Recording episode {s.episode_index}** "
                                 f"({s.elapsed_s():.1f} s, {s.frames} frames): {md_text(s.task)}")
        elif not episodes:
            text = self._mcap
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
