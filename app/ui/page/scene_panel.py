"""The 3-D view's panels: the scene (robot, W, target, hand: ``app.ui.page.scene``), the
camera image on W and in the frustum (``app.ui.page.scene_image``) and the gripper's
marker; with ``--bridge mujoco`` the physics scene's objects
(``app.ui.page.physics_panel``). Shared by every viewer: nothing is built per viewer."""

from __future__ import annotations

from collections.abc import Callable
from typing import TYPE_CHECKING

import viser

from app.geometry.mapper import HandMapper
from app.ui.page.camera_panel import CameraViewPanel
from app.ui.page.panel import PageSnapshot
from app.ui.page.scene import SceneView
from app.ui.page.scene_image import WorkspaceImage

if TYPE_CHECKING:
    from app.physics.world import PhysicsState
    from app.ui.page.physics_panel import PhysicsSceneView


class ScenePanel:
    """The 3-D scene from each snapshot.

    server: the viser server; scene: the robot, W, target and hand; image: the camera
    image on W; camera: the camera panel (whether the frame is live).
    """

    def __init__(self, server: viser.ViserServer, scene: SceneView, image: WorkspaceImage,
                 camera: CameraViewPanel) -> None:
        self._server = server
        self.scene = scene
        self.image = image
        self._camera = camera
        self.gripper = server.scene.add_icosphere("/gripper_state", radius=0.022,
                                                  color=(200, 200, 200), opacity=0.6)
        self.gripper_label = server.scene.add_label("/gripper_state/label", "gripper open",
                                                    position=(0.0, 0.0, 0.05))
        self._gripper_closed: bool | None = None
        self._last_frame = -1
        self._last_image_s = float("-inf")
        self.image_period_s: Callable[[], float] = lambda: 0.0
        """Least time between two camera images in the scene [s]; the page sets it from
        its viewers' scene quality (``app.ui.page.quality_panel``)."""

    def build(self, client: viser.ClientHandle) -> None:
        """Nothing per viewer."""
        return None

    def set_geometry(self, mapper: HandMapper, size_m: tuple[float, float]) -> None:
        """Redraw the image on W through ``mapper`` (W ``size_m`` [m]) after a profile
        switch or a K_s change."""
        self.image.set_geometry(mapper, size_m)
        self._last_frame = -1
        self._last_image_s = float("-inf")

    def refresh(self, page: PageSnapshot) -> None:
        """The robot, target, hand and gripper every tick; the gripper's colour and the
        camera image with a new snapshot whose frame is live (the image, warped and
        encoded, only while a viewer is connected, the first one getting the next frame,
        and at most once per ``image_period_s()``)."""
        snap = page.snap
        self.scene.update(snap)
        self.gripper.position = snap.robot.tool_R
        if not page.new:
            return
        closed = snap.gesture.gripper_closed
        if closed != self._gripper_closed:
            self._gripper_closed = closed
            self.gripper.color = (230, 120, 20) if closed else (200, 200, 200)
            self.gripper_label.text = "gripper closed" if closed else "gripper open"
        frame = snap.frame
        if (self._camera.live and frame is not None and frame.index != self._last_frame
                and self._server.get_clients()
                and page.now_s - self._last_image_s >= self.image_period_s()):
            self._last_frame = frame.index
            self._last_image_s = page.now_s
            self.image.show(frame.image_bgr)
            self.image.show_in_frustum(self.scene.handles.frustum, frame.image_bgr)


class PhysicsObjects:
    """The physics scene's objects at ``state()``'s poses every tick (``view``: the
    nodes)."""

    def __init__(self, view: PhysicsSceneView, state: Callable[[], PhysicsState]) -> None:
        self.view = view
        self._state = state

    def build(self, client: viser.ClientHandle) -> None:
        """Nothing per viewer."""
        return None

    def refresh(self, page: PageSnapshot) -> None:
        """Move the objects to the simulation's state."""
        self.view.update(self._state())
