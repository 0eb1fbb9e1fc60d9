"""The operator's controls: take control, mode, N, K_s, deadman, e-stop/reset, home, source.

Every viewer sees the controls; only the viewer holding control may change them (others get
a notification and the value snaps back). The e-stop works for everyone.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import viser

from app.errors import HandsFreeError
from app.gestures.config import COMMANDER_MODES
from app.ui.commands import TeleopControls, apply_command
from app.ui.control_arbiter import ControlArbiter


@dataclass
class ControlHandles:
    """GUI handles of the controls folder."""

    take: viser.GuiButtonHandle
    release: viser.GuiButtonHandle
    controller: viser.GuiMarkdownHandle
    enable: viser.GuiCheckboxHandle
    estop: viser.GuiButtonHandle
    reset: viser.GuiButtonHandle
    home: viser.GuiButtonHandle
    mode: viser.GuiDropdownHandle
    frames_to_pick: viser.GuiNumberHandle
    scale: viser.GuiNumberHandle
    source: viser.GuiDropdownHandle


class ControlsPanel:
    """Builds the controls in the current GUI container.

    controls: what the commands act on.
    arbiter: who may command.
    sources: source specs offered in the dropdown (the current one first).
    on_source: called with a spec when the controller picks another source; raises a
        :class:`HandsFreeError` when it cannot be opened.
    """

    def __init__(self, server: viser.ViserServer, controls: TeleopControls,
                 arbiter: ControlArbiter, sources: tuple[str, ...],
                 on_source: Callable[[str], None]) -> None:
        self._server = server
        self._controls = controls
        self._arbiter = arbiter
        self._on_source = on_source
        gui = server.gui
        s = controls.settings()
        self.handles = h = ControlHandles(
            take=gui.add_button("Take control", icon=viser.Icon.HAND_STOP),
            release=gui.add_button("Release control", visible=False),
            controller=gui.add_markdown("Nobody has control: viewing only."),
            enable=gui.add_checkbox("Enable (deadman)", initial_value=bool(s["enabled"])),
            estop=gui.add_button("E-STOP", color="red", icon=viser.Icon.ALERT_OCTAGON),
            reset=gui.add_button("Reset e-stop"),
            home=gui.add_button("Home", icon=viser.Icon.HOME),
            mode=gui.add_dropdown("Mode", COMMANDER_MODES, initial_value=s["mode"]),
            frames_to_pick=gui.add_number("N (index frames)", initial_value=int(s["frames_to_pick"]),
                                          min=1, max=60, step=1),
            scale=gui.add_number("K_s (W per H)", initial_value=float(s["scale"]), min=0.05,
                                 max=20.0, step=0.05),
            source=gui.add_dropdown("Source", sources, initial_value=sources[0]),
        )
        h.take.on_click(self._take)
        h.release.on_click(self._release)
        h.estop.on_click(lambda event: self._command(event, {"estop": True}, anyone=True))
        h.reset.on_click(lambda event: self._command(event, {"reset": True}))
        h.home.on_click(lambda event: self._command(event, {"home": True}))
        h.enable.on_update(lambda event: self._command(event, {"enable": h.enable.value}))
        h.mode.on_update(lambda event: self._command(event, {"mode": h.mode.value}))
        h.frames_to_pick.on_update(
            lambda event: self._command(event, {"frames_to_pick": int(h.frames_to_pick.value)}))
        h.scale.on_update(lambda event: self._command(event, {"scale": float(h.scale.value)}))
        h.source.on_update(self._source)
        self._last_source = sources[0]

    def refresh_controller(self) -> None:
        """Show who holds control."""
        holder = self._arbiter.holder
        text = ("Nobody has control: viewing only." if holder is None
                else f"Control: **{holder.label}**; other viewers view only.")
        h = self.handles
        if h.controller.content != text:
            h.controller.content = text
        h.release.visible = holder is not None and holder.kind == "viser"

    def sync(self) -> None:
        """Put the widgets back to the settings in force."""
        s = self._controls.settings()
        h = self.handles
        h.enable.value = bool(s["enabled"])  # type: ignore[misc]  # viser's handle types hide the value setter
        h.mode.value = s["mode"]  # type: ignore[misc]  # viser's handle types hide the value setter
        h.frames_to_pick.value = int(s["frames_to_pick"])  # type: ignore[misc]  # viser's handle types hide the value setter
        h.scale.value = float(s["scale"])  # type: ignore[misc]  # viser's handle types hide the value setter

    def _notify(self, event: viser.GuiEvent, title: str, body: str, error: bool = True) -> None:
        if event.client is not None:
            event.client.add_notification(title, body, auto_close_seconds=4.0,
                                          color="red" if error else "green")

    def _take(self, event: viser.GuiEvent) -> None:
        if event.client_id is None:
            return
        if self._arbiter.take_viewer(event.client_id):
            self._notify(event, "You have control", "Other viewers can only watch.", error=False)
        else:
            holder = self._arbiter.holder
            self._notify(event, "View only", f"Control is held by {holder.label if holder else '?'}.")
        self.refresh_controller()

    def _release(self, event: viser.GuiEvent) -> None:
        if event.client_id is not None:
            self._arbiter.release_viewer(event.client_id, f"viewer #{event.client_id} let go")
        self.refresh_controller()

    def _command(self, event: viser.GuiEvent, body: dict[str, Any], anyone: bool = False) -> None:
        if event.client_id is None:
            return  # our own assignment (sync); nothing to apply
        if not anyone and not self._arbiter.is_viewer_controller(event.client_id):
            self._notify(event, "View only", "Press 'Take control' first; only the controller "
                                             "can command the robot.")
            self.sync()
            return
        try:
            apply_command(self._controls, body)
        except HandsFreeError as exc:
            self._notify(event, "Command refused", str(exc))
        self.sync()

    def _source(self, event: viser.GuiEvent) -> None:
        if event.client_id is None:
            return
        h = self.handles
        if not self._arbiter.is_viewer_controller(event.client_id):
            self._notify(event, "View only", "Press 'Take control' first to change the source.")
            h.source.value = self._last_source  # type: ignore[misc]  # viser's handle types hide the value setter
            return
        try:
            self._on_source(h.source.value)
        except HandsFreeError as exc:
            self._notify(event, "Source not available", str(exc))
            h.source.value = self._last_source  # type: ignore[misc]  # viser's handle types hide the value setter
            return
        self._last_source = h.source.value
