"""The operator's controls, one set per viewer: deadman, reset e-stop, home, mode, N,
scale, source (the deadman's checkbox sits in the safety bar, the rest in *Controls*).

Every viewer gets its own widgets (viser's per-client GUI), so a viewer who does not hold
control sees them disabled instead of being refused after the fact. A command that still
arrives from a viewer without control (a race with a release) is refused with a
notification and the widget snaps back. E-STOP and Take control live in the safety bar
(``app.ui.page.safety_bar``).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, fields
from typing import Any

import viser

from app.errors import HandsFreeError
from app.gestures.config import COMMANDER_MODES
from app.seam.commands import PageViewer
from app.teleop.rules import CommandRules
from app.ui.commands import commands_from_json


@dataclass
class ControlHandles:
    """GUI handles of one viewer's controls."""

    enable: viser.GuiCheckboxHandle
    reset: viser.GuiButtonHandle
    home: viser.GuiButtonHandle
    mode: viser.GuiDropdownHandle
    frames_to_pick: viser.GuiNumberHandle
    scale: viser.GuiNumberHandle
    source: viser.GuiDropdownHandle

    def all(self) -> list:
        """Every handle, in field order."""
        return [getattr(self, f.name) for f in fields(self)]


def add_enable(gui, enabled: bool, order: float) -> viser.GuiCheckboxHandle:
    """One viewer's Enable (deadman) checkbox at GUI ``order`` of ``gui``'s current
    container, ticked when ``enabled``."""
    return gui.add_checkbox("Enable (deadman)", initial_value=enabled, order=order,
                            hint="Motion is allowed only while this is ticked")


class ControlsPanel:
    """Builds one viewer's controls in the current GUI container.

    gui: that viewer's GUI (``client.gui``); client_id: the viewer.
    controls: the session's command rules (``TeleopSession.rules``; its arbiter says who
        may command).
    sources: source specs offered in the dropdown (the current one first).
    on_source: called with a spec when the controller picks another source; raises a
        :class:`HandsFreeError` when it cannot be opened.
    enable: the viewer's Enable (deadman) checkbox, built in its safety bar
        (:func:`add_enable`), so it is on screen with E-STOP and Take control.
    """

    def __init__(self, gui, client_id: int, controls: CommandRules, sources: tuple[str, ...],
                 on_source: Callable[[str], None], enable: viser.GuiCheckboxHandle) -> None:
        self.client_id = client_id
        self._controls = controls
        self._arbiter = controls.arbiter
        self._on_source = on_source
        s = controls.settings()
        self.handles = h = ControlHandles(
            enable=enable,
            reset=gui.add_button("Reset e-stop", hint="Clears a latched e-stop; moves nothing"),
            home=gui.add_button("Home", icon=viser.Icon.HOME,
                                hint="Send the arm to its home pose"),
            mode=gui.add_dropdown("Mode", COMMANDER_MODES, initial_value=s["mode"],
                                  hint="discrete: point and hold still to pick a target "
                                       "(the paper); continuous: follow the index while held"),
            frames_to_pick=gui.add_number("Frames to pick", initial_value=int(s["frames_to_pick"]),
                                          min=1, max=60, step=1,
                                          hint="N: how many still index frames pick a target"),
            scale=gui.add_number("Scale (robot m per table m)", initial_value=float(s["scale"]),
                                 min=0.05, max=20.0, step=0.05,
                                 hint="K_s: a 1 cm hand motion on the table moves the tool "
                                      "K_s cm in the robot workspace W"),
            source=gui.add_dropdown("Source", sources, initial_value=sources[0],
                                    hint="Where camera frames come from"),
        )
        h.reset.on_click(lambda event: self._command(event, {"reset": True}))
        h.home.on_click(lambda event: self._command(event, {"home": True}))
        h.enable.on_update(lambda event: self._command(event, {"enable": h.enable.value}))
        h.mode.on_update(lambda event: self._command(event, {"mode": h.mode.value}))
        h.frames_to_pick.on_update(
            lambda event: self._command(event, {"frames_to_pick": int(h.frames_to_pick.value)}))
        h.scale.on_update(lambda event: self._command(event, {"scale": float(h.scale.value)}))
        h.source.on_update(self._source)
        self._last_source = sources[0]
        self._enabled_for: bool | None = None
        self._deadman_seen = bool(s["enabled"])

    def refresh(self, source: str | None = None) -> None:
        """Enable the widgets only while this viewer holds control; show ``source``; tick
        or untick Enable as soon as the deadman changes on the server (an e-stop, a
        release or the wizard drops it), not only after this viewer's next command."""
        mine = self._arbiter.is_viewer_controller(self.client_id)
        if mine != self._enabled_for:
            for handle in self.handles.all():
                handle.disabled = not mine
            self._enabled_for = mine
        h = self.handles
        deadman = bool(self._controls.settings()["enabled"])
        if deadman != self._deadman_seen:  # the server changed it (e-stop, release, wizard)
            self._deadman_seen = deadman
            h.enable.value = deadman  # type: ignore[misc]  # viser's handle types hide the value setter
        if source is not None and source != self._last_source and source in h.source.options:
            h.source.value = source  # type: ignore[misc]  # viser's handle types hide the value setter
            self._last_source = source

    def sync(self) -> None:
        """Put the widgets back to the settings in force."""
        s = self._controls.settings()
        h = self.handles
        h.enable.value = bool(s["enabled"])  # type: ignore[misc]  # viser's handle types hide the value setter
        h.mode.value = s["mode"]  # type: ignore[misc]  # viser's handle types hide the value setter
        h.frames_to_pick.value = int(s["frames_to_pick"])  # type: ignore[misc]  # viser's handle types hide the value setter
        h.scale.value = float(s["scale"])  # type: ignore[misc]  # viser's handle types hide the value setter

    def _notify(self, event: viser.GuiEvent, title: str, body: str) -> None:
        if event.client is not None:
            event.client.add_notification(title, body, auto_close_seconds=4.0, color="red")

    def _command(self, event: viser.GuiEvent, body: dict[str, Any]) -> None:
        if event.client_id is None:
            return  # our own assignment (sync); nothing to apply
        if not self._arbiter.is_viewer_controller(event.client_id):
            self._notify(event, "View only", "Press 'Take control' first; only the controller "
                                             "can command the robot.")
            self.sync()
            return
        try:
            self._controls.apply(commands_from_json(body), PageViewer(event.client_id))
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
