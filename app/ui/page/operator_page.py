"""The operator's page as laid out: the safety bar on top of every viewer's panel, each
viewer's camera view and overlay switches, the HUD, the per-viewer controls, and the live
camera image on W in the 3-D scene.

The UI thread calls :meth:`OperatorPage.update` with each snapshot; everything it draws
comes from that snapshot, the arbiter and the live calibration.
"""

from __future__ import annotations

import socket
import time
from collections.abc import Callable

import viser

from app.geometry.mapper import HandMapper
from app.seam.snapshot import StateSnapshot
from app.sources import FrameSource
from app.teleop.control_arbiter import ControlArbiter
from app.teleop.rules import CommandRules
from app.ui.page.camera_panel import CameraPanel
from app.ui.page.scene import SceneView
from app.ui.page.scene_image import WorkspaceImage
from app.ui.page.viewers import Viewers


def lan_address() -> str | None:
    """This machine's address on its local network (no packet is sent), or None."""
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        try:
            s.connect(("10.254.254.254", 1))
            address = s.getsockname()[0]
        except OSError:
            return None
    return None if address.startswith("127.") else address


class OperatorPage:
    """Builds the Teleop tab's contents (inside the current container) and updates them.

    server: the viser server; scene: the 3-D scene; mapper: the live calibration;
    size_m: W's size [m]; teleop: what commands act on; arbiter: who may command;
    sources: the source dropdown's choices; on_source: switches the source;
    estop: called with who pressed E-STOP.
    camera_width_px: width of the camera view, docked left of the 3-D view [px].
    let: ``let(handle, action)`` tells the control gate what a widget's press is (each
        viewer's E-STOP, Space command and Take control button), or None.
    """

    def __init__(self, server: viser.ViserServer, scene: SceneView, mapper: HandMapper,
                 size_m: tuple[float, float], teleop: CommandRules,
                 arbiter: ControlArbiter, sources: tuple[str, ...],
                 on_source: Callable[[str], None], estop: Callable[[str], None],
                 camera_width_px: int = 520, let=None) -> None:
        self._scene = scene
        self._mapper = mapper
        self._size_m = size_m
        gui = server.gui
        self.camera = CameraPanel(mapper, size_m)
        self.camera.add_hud(gui)
        self.controls_folder = gui.add_folder("Controls")
        self.show_folder = gui.add_folder("Show", expand_by_default=False)
        self.api_note = gui.add_markdown("")
        self.scene_image = WorkspaceImage(server)
        self.scene_image.set_geometry(mapper, size_m)
        self.viewers = Viewers(server, self.controls_folder, teleop, arbiter, sources,
                               on_source, estop, camera=self.camera,
                               show_container=self.show_folder,
                               camera_width_px=camera_width_px,
                               on_scene_image=self.scene_image.set_visible, let=let)
        self.gripper = server.scene.add_icosphere("/gripper_state", radius=0.022,
                                                  color=(200, 200, 200), opacity=0.6)
        self.gripper_label = server.scene.add_label("/gripper_state/label", "gripper open",
                                                    position=(0.0, 0.0, 0.05))
        self._gripper_closed: bool | None = None
        self.capture_url: str | None = None
        self.qr_url: str | None = None
        self._last_frame = -1

    def set_api(self, api_url: str, exposed_port: int | None, key_query: str = "") -> None:
        """Link the capture page (``key_query``: ``?key=…`` when the server needs its
        launch key); with ``exposed_port`` (the server listens beyond this machine) a QR
        code of its address on the local network is offered too."""
        self.capture_url = f"{api_url}/{key_query}"
        self.api_note.content = (f"Browser camera page and HTTP API: "
                                 f"[{api_url}]({self.capture_url})")
        lan = lan_address() if exposed_port is not None else None
        self.qr_url = None if lan is None else f"http://{lan}:{exposed_port}/{key_query}"

    def set_geometry(self) -> None:
        """Redraw what depends on the calibration (after a profile switch or K_s change)."""
        self.scene_image.set_geometry(self._mapper, self._size_m)
        self._last_frame = -1

    def update(self, snap: StateSnapshot, source: FrameSource, source_spec: str,
               new_snapshot: bool) -> None:
        """Show ``snap`` (of ``source``): the bars and controls every call, the camera
        and the W image when the snapshot is new."""
        self.viewers.refresh(snap.robot, source_spec)
        self.gripper.position = snap.robot.tool_R
        if not new_snapshot:
            return
        closed = snap.gesture.gripper_closed
        if closed != self._gripper_closed:
            self._gripper_closed = closed
            self.gripper.color = (230, 120, 20) if closed else (200, 200, 200)
            self.gripper_label.text = "gripper closed" if closed else "gripper open"
        live = self.camera.update(snap, source, self.capture_url, self.qr_url,
                                  time.monotonic())
        self.viewers.show_camera(snap, live)
        frame = snap.frame
        if live and frame is not None and frame.index != self._last_frame:
            self._last_frame = frame.index
            self.scene_image.show(frame.image_bgr)
            self.scene_image.show_in_frustum(self._scene.handles.frustum, frame.image_bgr)
