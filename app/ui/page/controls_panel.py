"""The operator's controls, one set per viewer: deadman, reset e-stop, home, mode, N,
scale, source (the deadman's checkbox sits in the safety bar, the rest in *Controls*).

Every viewer gets its own widgets (viser's per-client GUI), so a viewer who does not hold
control sees them disabled instead of being refused after the fact. A command that still
arrives from a viewer without control (a race with a release) is refused with a
notification and the widget snaps back. E-STOP and Take control live in the safety bar
(``app.ui.page.safety_bar``). :class:`ControlsFolder` is the page's panel that builds each
viewer's set. Every change goes to ``TeleopSession.apply`` (the source too:
:class:`~app.seam.commands.SwitchSource`).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import viser

from app.errors import HandsFreeError
from app.gestures.config import COMMANDER_MODES
from app.seam.commands import PageViewer, SwitchSource
from app.teleop.session import TeleopSession
from app.ui.commands import commands_from_json
from app.ui.page.panel import PageSnapshot
from app.ui.page.safety_bar import ENABLE_ORDER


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
        return [self.enable, self.reset, self.home, self.mode, self.frames_to_pick, self.scale,
                self.source]


def add_enable(gui, enabled: bool, order: float) -> viser.GuiCheckboxHandle:
    """One viewer's Enable (deadman) checkbox at GUI ``order`` of ``gui``'s current
    container, ticked when ``enabled``."""
    return gui.add_checkbox("Enable (deadman)", initial_value=enabled, order=order,
                            hint="Motion is allowed only while this is ticked")


class ControlsPanel:
    """Builds one viewer's controls in the current GUI container.

    gui: that viewer's GUI (``client.gui``); client_id: the viewer.
    session: what the commands go to (``TeleopSession.apply``; its arbiter says who may
        command).
    sources: source specs offered in the dropdown (the current one first).
    enable: the viewer's Enable (deadman) checkbox, built in its safety bar
        (:func:`add_enable`), so it is on screen with E-STOP and Take control.
    """

    def __init__(self, gui, client_id: int, session: TeleopSession, sources: tuple[str, ...],
                 enable: viser.GuiCheckboxHandle) -> None:
        self.client_id = client_id
        self._session = session
        self._controls = session.rules
        self._arbiter = session.arbiter
        s = self._controls.settings()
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
        self._settings_seen = dict(s)

    def refresh(self, page: PageSnapshot) -> None:
        """Enable the widgets only while this viewer holds control; show the running
        source; follow the settings as soon as they change on the server (an e-stop, a
        release or the wizard drops the deadman; a new profile brings its K_s), not only
        after this viewer's next command."""
        mine = self._arbiter.is_viewer_controller(self.client_id)
        if mine != self._enabled_for:
            for handle in self.handles.all():
                handle.disabled = not mine
            self._enabled_for = mine
        h = self.handles
        settings = self._controls.settings()
        if settings != self._settings_seen:  # the server changed them
            self.sync()
        source = page.source_spec
        if source != self._last_source and source in h.source.options:
            h.source.value = source  # type: ignore[misc]  # viser's handle types hide the value setter
            self._last_source = source

    def sync(self) -> None:
        """Put the widgets back to the settings in force."""
        s = self._controls.settings()
        self._settings_seen = dict(s)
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
            self._session.apply(commands_from_json(body), PageViewer(event.client_id))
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
            self._session.apply(SwitchSource(h.source.value), PageViewer(event.client_id))
        except HandsFreeError as exc:
            self._notify(event, "Source not available", str(exc))
            h.source.value = self._last_source  # type: ignore[misc]  # viser's handle types hide the value setter
            return
        self._last_source = h.source.value


class ControlsFolder:
    """The page's panel of controls: the *Controls* folder, built in the current GUI
    container, with one :class:`ControlsPanel` per viewer in it (its Enable in the bar).

    gui: the shared GUI (``server.gui``); session: what the commands go to;
    sources: the source dropdown's choices (the current one first).
    """

    def __init__(self, gui, session: TeleopSession, sources: tuple[str, ...]) -> None:
        self.folder = gui.add_folder("Controls")
        self._session = session
        self._sources = sources

    def build(self, client: viser.ClientHandle) -> ControlsPanel:
        """Viewer ``client``'s controls, in the folder; its Enable in its safety bar."""
        enabled = bool(self._session.rules.settings()["enabled"])
        enable = add_enable(client.gui, enabled, order=ENABLE_ORDER)
        with self.folder:
            return ControlsPanel(client.gui, client.client_id, self._session, self._sources,
                                 enable)

    def refresh(self, page: PageSnapshot) -> None:
        """Nothing shared: each viewer's controls follow the tick."""
