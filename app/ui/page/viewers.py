"""Per-viewer parts of the page: each viser client gets its own safety bar and controls.

Built when the viewer connects (inside the Teleop tab for the controls), dropped when it
goes; the UI thread refreshes them all from the same snapshot. Other parts of the page
add their own per-viewer widgets with :meth:`Viewers.add_part` (the Record folder's
buttons, the Calibration tab's view-only veil).
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Protocol

import viser

from app.seam.snapshot import RobotView, StateSnapshot
from app.security.gate import ESTOP, RELEASE_CONTROL, TAKE_CONTROL
from app.teleop.control_arbiter import ControlArbiter
from app.teleop.rules import CommandRules
from app.ui.page.camera_panel import CameraPanel
from app.ui.page.camera_view import PHONE_WIDTH_PX, CameraView
from app.ui.page.controls_panel import ControlsPanel, add_enable
from app.ui.page.safety_bar import ENABLE_ORDER, SafetyBar


class ViewerPart(Protocol):
    """A per-viewer part added with :meth:`Viewers.add_part`."""

    def refresh(self) -> None:
        """Follow the state in force (the UI thread, every tick); send only changes."""


@dataclass(frozen=True)
class PartBuilder:
    """Builds one viewer's part (``build(client)``) inside ``container``, a server-side
    GUI container."""

    container: viser.GuiFolderHandle | viser.GuiTabHandle
    build: Callable[[viser.ClientHandle], ViewerPart]


@dataclass
class Viewer:
    """One viewer's bar, controls, camera view and the parts added later (by builder)."""

    bar: SafetyBar
    controls: ControlsPanel
    camera: CameraView
    parts: dict[int, ViewerPart] = field(default_factory=dict)


class Viewers:
    """The connected viewers' per-client GUI.

    server: the viser server; controls_container: where each viewer's controls go (a
        server-side folder or tab); teleop: what commands act on; arbiter: who may command;
    sources: the source dropdown's choices; on_source: switches the source;
    estop: called with who pressed it ("viewer #3").
    camera: the shared part of the camera views; show_container: where each viewer's
        *Show* switches go; camera_width_px: width of the docked camera panel [px];
        on_scene_image: switches the camera image on W in the 3-D view (everyone's).
    let: ``let(handle, action)`` of the control gate (``app.security.viser_gate``): the
        presses every viewer may make (E-STOP, Space, Take control, its own overlays), or
        None.
    """

    def __init__(self, server: viser.ViserServer, controls_container, teleop: CommandRules,
                 arbiter: ControlArbiter, sources: tuple[str, ...],
                 on_source: Callable[[str], None], estop: Callable[[str], None], *,
                 camera: CameraPanel, show_container, camera_width_px: int,
                 on_scene_image: Callable[[bool], None],
                 let: Callable[[object, str], None] | None = None) -> None:
        self._let = let
        self._camera = camera
        self._show_container = show_container
        self._camera_width_px = camera_width_px
        self._on_scene_image = on_scene_image
        self.scene_image_on = True
        self._server = server
        self._container = controls_container
        self._teleop = teleop
        self._arbiter = arbiter
        self._sources = sources
        self._on_source = on_source
        self._estop = estop
        self._lock = threading.Lock()
        self._viewers: dict[int, Viewer] = {}
        self._builders: list[PartBuilder] = []
        self._build_lock = threading.Lock()
        server.on_client_connect(self._connect)
        server.on_client_disconnect(self._disconnect)
        for client in server.get_clients().values():
            self._connect(client)

    def _connect(self, client: viser.ClientHandle) -> None:
        if self.get(client.client_id) is not None:
            return
        bar = SafetyBar(client, self._arbiter, self._estop)
        if self._let is not None:
            for handle, action in ((bar.estop_button, ESTOP), (bar.hotkey, ESTOP),
                                   (bar.take, TAKE_CONTROL), (bar.release, RELEASE_CONTROL)):
                self._let(handle, action)
        enable = add_enable(client.gui, bool(self._teleop.settings()["enabled"]),
                            order=ENABLE_ORDER)
        with self._container:
            controls = ControlsPanel(client.gui, client.client_id, self._teleop,
                                     self._sources, self._on_source, enable)
        camera = CameraView(client, self._show_container, self._camera_width_px,
                            self._scene_image, self._let)
        camera.show_scene_image(self.scene_image_on)
        with self._lock:
            self._viewers[client.client_id] = Viewer(bar, controls, camera)
        self._build_parts(client)

    def add_part(self, container: viser.GuiFolderHandle | viser.GuiTabHandle,
                 build: Callable[[viser.ClientHandle], ViewerPart]) -> None:
        """Give every viewer, connected now or later, the part ``build(client)`` built
        inside ``container`` (a server-side folder or tab)."""
        with self._lock:
            self._builders.append(PartBuilder(container, build))
        for client in self._server.get_clients().values():
            self._build_parts(client)

    def _build_parts(self, client: viser.ClientHandle) -> None:
        """Build the parts ``client`` lacks (once each, whichever thread comes first)."""
        with self._build_lock:
            viewer = self.get(client.client_id)
            if viewer is None:
                return
            with self._lock:
                builders = list(enumerate(self._builders))
            for index, builder in builders:
                if index in viewer.parts:
                    continue
                try:
                    with builder.container:
                        part = builder.build(client)
                except RuntimeError:
                    if client.client_id in self._server.get_clients():
                        raise
                    return  # it went away meanwhile
                # a new dict, not an insertion: the UI thread may be iterating
                viewer.parts = {**viewer.parts, index: part}

    def _scene_image(self, visible: bool) -> None:
        self.scene_image_on = visible
        self._on_scene_image(visible)
        self._each(lambda viewer: viewer.camera.show_scene_image(visible))

    def _disconnect(self, client: viser.ClientHandle) -> None:
        with self._lock:
            self._viewers.pop(client.client_id, None)

    def get(self, client_id: int) -> Viewer | None:
        """The viewer ``client_id``'s parts, or None."""
        with self._lock:
            return self._viewers.get(client_id)

    def _each(self, action: Callable[[Viewer], None]) -> None:
        """Run ``action`` on every connected viewer; a viewer that went away meanwhile
        (its widgets already removed by viser) is dropped."""
        connected = self._server.get_clients()
        with self._lock:
            viewers = list(self._viewers.items())
        for client_id, viewer in viewers:
            if client_id not in connected:
                continue
            try:
                action(viewer)
            except RuntimeError:
                if client_id in self._server.get_clients():
                    raise
                with self._lock:
                    self._viewers.pop(client_id, None)

    def refresh(self, robot: RobotView, source: str | None = None) -> None:
        """Every bar shows ``robot`` and the controller; controls follow control."""
        def show(viewer: Viewer) -> None:
            viewer.bar.refresh(robot)
            viewer.controls.refresh(source)
            viewer.camera.allow_shared(self._arbiter.is_viewer_controller(
                viewer.bar.client_id))
            for part in list(viewer.parts.values()):
                part.refresh()
        self._each(show)

    def show_camera(self, snap: StateSnapshot, live: bool) -> None:
        """Every viewer's camera view: the shared state and ``snap``'s frame with that
        viewer's overlays (``live``), else the empty state's placeholder; each image
        drawn and sent only to the viewers whose page shows it (``CameraView.wanted``)."""
        panel = self._camera
        now_s = time.monotonic()

        def image(width_px: int, options) -> bytes | None:
            if live:
                return panel.frames.jpeg(snap, options, width_px)
            return panel.placeholder_jpeg(width_px)

        def show(viewer: Viewer) -> None:
            view = viewer.camera
            docked, phone = view.wanted(now_s)
            jpeg = image(panel.width_px, view.options) if docked else None
            phone_jpeg = image(PHONE_WIDTH_PX, view.options) if phone else None
            view.show(panel.state, jpeg, phone_jpeg, now_s)
        self._each(show)

    def sync(self) -> None:
        """Every viewer's widgets back to the settings in force."""
        self._each(lambda viewer: viewer.controls.sync())
