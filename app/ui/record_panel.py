"""The page's recording controls: task, Record, Stop & save, Discard, and the status
(episode counter, elapsed time, frames dropped from the recording).

Everyone sees them; only the viewer holding control may use them, like every other
control that changes anything: :class:`app.security.viser_gate.ViserGate` refuses the
events of anyone else before they reach a callback, and each callback asks the same
:class:`~app.security.gate.ControlGate` again.
"""

from __future__ import annotations

import viser

from app.errors import HandsFreeError
from app.record.commands import apply_record_command
from app.security.gate import COMMAND, ControlGate


class RecordPanel:
    """Builds the controls in the current GUI container; :meth:`refresh` updates the status."""

    def __init__(self, server: viser.ViserServer, recorder, gate: ControlGate) -> None:
        self._recorder = recorder
        self._gate = gate
        gui = server.gui
        episodes = recorder.dataset is not None  # MCAP only: the status, no buttons
        self.task = gui.add_text("Task", initial_value="", visible=episodes)
        self.record = gui.add_button("Record", icon=viser.Icon.PLAYER_RECORD, visible=episodes)
        self.stop = gui.add_button("Stop & save", icon=viser.Icon.DEVICE_FLOPPY,
                                   visible=episodes)
        self.discard = gui.add_button("Discard", icon=viser.Icon.TRASH, visible=episodes)
        self.status = gui.add_markdown("")
        self._mcap = "" if recorder.mcap is None else f"Session → `{recorder.mcap.path}`. "
        self.record.on_click(lambda e: self._act(e, "start"))
        self.stop.on_click(lambda e: self._act(e, "stop"))
        self.discard.on_click(lambda e: self._act(e, "discard"))
        self._shown = ""
        self.stop.disabled = self.discard.disabled = True
        self.refresh()

    def _act(self, event: viser.GuiEvent, action: str) -> None:
        if not self._gate.viewer_may(event.client_id, COMMAND):
            self._notify(event, "View only", "Take control to record episodes.")
            return
        body = {"action": action, **({"task": self.task.value} if action == "start" else {})}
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
        """Show the recorder's status (call from the UI loop)."""
        s = self._recorder.status
        if s.recording:
            text = self._mcap + (f"**● Recording episode {s.episode_index}** ({s.elapsed_s():.1f} s, "
                    f"{s.frames} frames): {s.task}")
        elif self._recorder.dataset is None:
            text = self._mcap
        else:
            text = f"Not recording. Episodes saved this session: {s.saved}"
        if s.dropped:
            text += (f"\n\n**{s.dropped} frames dropped from the recording** (the writer fell "
                     "behind; the robot was not slowed)")
        if s.last_error:
            text += f"\n\n{s.last_error}"
        if text != self._shown:
            self.status.content = text
            self._shown = text
        if self.record.disabled != s.recording:
            self.record.disabled = s.recording
            self.stop.disabled = self.discard.disabled = not s.recording
