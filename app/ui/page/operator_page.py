"""The operator's page as laid out: its panels (``app.ui.page.panel``), listed once, in
page order, in :attr:`OperatorPage.panels`: the safety bar on top of every viewer's panel
(its Enable built with the controls), the controls, each viewer's camera view with the
HUD, the Record and Scene folders, the 3-D scene (the live camera image on W in it) and the
Calibration tab's veil.

The UI thread calls :meth:`OperatorPage.refresh` with each tick's snapshot; everything
drawn comes from that snapshot, the arbiter and the live calibration.
"""

from __future__ import annotations

import socket
from collections.abc import Callable
from dataclasses import dataclass

import viser

from app.teleop.session import TeleopSession
from app.ui.page.camera_panel import CameraLinks, CameraPanel, CameraViewPanel
from app.ui.page.controls_panel import ControlsFolder
from app.ui.page.panel import PageSnapshot, Panel
from app.ui.page.quality_panel import QualityPanel
from app.ui.page.safety_bar import BarPanel
from app.ui.page.scene import SceneView
from app.ui.page.scene_image import WorkspaceImage
from app.ui.page.scene_panel import PhysicsObjects, ScenePanel
from app.ui.page.viewers import Viewers
from app.ui.wizard.view_only import VeilPanel

RECORDING_OFF = ("**Recording is off.** To record demonstrations, start the app with "
                 "`handsfree serve --dataset DIR` (a LeRobot dataset; `--mcap FILE.mcap` "
                 "records the whole session); a *Record* folder then shows here.")
"""The Teleop tab's line where the *Record* folder would be, without --dataset / --mcap."""

CAMERA_WIDTH_PX = 520
"""Width of the camera view, docked left of the 3-D view [px]."""


def lan_address() -> str | None:
    """This machine's address on its local network (no packet is sent), or None."""
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        try:
            s.connect(("10.254.254.254", 1))
            address = s.getsockname()[0]
        except OSError:
            return None
    return None if address.startswith("127.") else address


@dataclass(frozen=True)
class PageContext:
    """What the page is built from.

    server: the viser server; session: what the page shows and commands;
    scene: the 3-D scene; teleop, calibration: the page's two tabs;
    sources: the source dropdown's choices (the current one first);
    let: ``let(handle, action)`` of the control gate (``app.security.viser_gate``): the
        presses every viewer may make (E-STOP, Space, Take control, its own overlays);
    scene_controls: the wizard's scene nodes that are controls (veiled per viewer);
    scene_quality: ``--scene-quality`` (``app.config.SCENE_QUALITIES``).
    """

    server: viser.ViserServer
    session: TeleopSession
    scene: SceneView
    teleop: viser.GuiTabHandle
    calibration: viser.GuiTabHandle
    sources: tuple[str, ...]
    let: Callable[[object, str], None]
    scene_controls: tuple[str, ...] = ()
    scene_quality: str = "auto"


class OperatorPage:
    """Builds the Teleop tab's contents (in ``ctx.teleop``) and the page's panels; no
    viewer gets its parts before :meth:`open`."""

    def __init__(self, ctx: PageContext) -> None:
        server, session = ctx.server, ctx.session
        gui = server.gui
        self._session = session
        self._size_m = session.robot_model.config.workspace.size_m
        self.camera = CameraPanel(session.mapper, self._size_m)
        with ctx.teleop:
            self.camera.add_hud(gui)
            controls = ControlsFolder(gui, session, ctx.sources)
            self.controls_folder = controls.folder
            self.show_folder = gui.add_folder("Show", expand_by_default=False)
            self.api_note = gui.add_markdown("")
            self.record_panel = self._record_panel(gui)
            self.physics_panel = self._physics_panel(gui)
        self.scene_image = WorkspaceImage(server)
        self.scene_image.set_geometry(session.mapper, self._size_m)
        self.camera_views = CameraViewPanel(self.camera, session.arbiter, self.show_folder,
                                            self.scene_image, ctx.let, CAMERA_WIDTH_PX)
        self.quality = QualityPanel(server, ctx.teleop, ctx.scene_quality,
                                    ctx.scene.full_robot if ctx.scene_quality == "auto" else (),
                                    ctx.let)
        self.camera_views.image_period_s = self.quality.image_period_s
        self.scene = ScenePanel(server, ctx.scene, self.scene_image, self.camera_views)
        self.scene.image_period_s = self.quality.shared_image_period_s
        self.physics_view = self._physics_view(server)
        self.panels: tuple[Panel, ...] = tuple(panel for panel in (
            BarPanel(session, ctx.let),
            controls,
            self.camera_views,
            self.record_panel,
            self.physics_panel,
            self.physics_view,
            self.scene,
            self.quality,
            VeilPanel(ctx.calibration, session.arbiter, ctx.scene_controls),
        ) if panel is not None)
        """Every panel of the page, in page order (the UI thread refreshes them so)."""
        self.viewers = Viewers(server, self.panels)
        self.capture_url: str | None = None
        self.qr_url: str | None = None

    def _record_panel(self, gui):
        """With --dataset / --mcap the *Record* folder, else a line saying how to record."""
        if self._session.episode_recorder is None:
            gui.add_markdown(RECORDING_OFF)
            return None
        from app.ui.page.record_panel import RecordPanel

        return RecordPanel(self._session, gui.add_folder("Record"))

    def _physics_panel(self, gui):
        """With ``--bridge mujoco``: the *Scene* folder."""
        if self._session.physics is None:
            return None
        from app.ui.page.physics_panel import PhysicsPanel

        return PhysicsPanel(self._session, gui.add_folder("Scene"))

    def _physics_view(self, server: viser.ViserServer) -> PhysicsObjects | None:
        """With ``--bridge mujoco``: the scene's objects in the 3-D view."""
        physics = self._session.physics
        if physics is None:
            return None
        from app.ui.page.physics_panel import PhysicsSceneView

        return PhysicsObjects(PhysicsSceneView(server, physics.world.scene), physics.state)

    def open(self) -> None:
        """Give every viewer, connected now or later, its parts of every panel."""
        self.viewers.open()

    def set_api(self, api_url: str, exposed_port: int | None, key_query: str = "") -> None:
        """Link the capture page (``key_query``: ``?key=…`` when the server needs its
        launch key); with ``exposed_port`` (the server listens beyond this machine) a QR
        code of its address on the local network is offered too."""
        self.capture_url = f"{api_url}/{key_query}"
        self.api_note.content = (f"Browser camera page and HTTP API: "
                                 f"[{api_url}]({self.capture_url})")
        lan = lan_address() if exposed_port is not None else None
        self.qr_url = None if lan is None else f"http://{lan}:{exposed_port}/{key_query}"
        self.camera_views.links = CameraLinks(self.capture_url, self.qr_url)

    def set_geometry(self) -> None:
        """Redraw what depends on the calibration (after a profile switch or K_s change)."""
        self.scene.set_geometry(self._session.mapper, self._size_m)

    def refresh(self, page: PageSnapshot) -> None:
        """Every panel, then every viewer's parts, from ``page``."""
        self.viewers.refresh(page)
