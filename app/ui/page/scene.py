"""The 3-D scene: the robot with live joints, the workspace W, target, reached point, the
operator's hand mapped into W (the paper's AR) and the camera frustum. Scene frame = R."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import viser
from viser.extras import ViserUrdf

from app.robot.display import DisplayRobot
from app.seam.snapshot import StateSnapshot
from app.types import HAND_CONNECTIONS
from app.ui.page.light_robot import MeshNode, full_mesh_nodes, light_urdf
from app.ui.page.scene_quality import configure_lighting
from app.ui.page.view_camera import ViewFraming

_EDGES = np.array(HAND_CONNECTIONS)


@dataclass(frozen=True)
class SceneGeometry:
    """Where things are in the robot frame R.

    workspace_corners_R: (4, 3) corners of W in [m], in order around the rectangle.
    camera_position_R: (3,) the camera's centre mapped into R [m], or None.
    camera_wxyz_R: (4,) its orientation (w, x, y, z) in R, or None.
    camera_fov_rad: vertical field of view in [rad]; camera_aspect: width / height.
    """

    workspace_corners_R: np.ndarray
    camera_position_R: np.ndarray | None = None
    camera_wxyz_R: np.ndarray | None = None
    camera_fov_rad: float = 0.8
    camera_aspect: float = 4.0 / 3.0


@dataclass
class SceneHandles:
    """Scene nodes updated live."""

    urdf: ViserUrdf
    target: viser.IcosphereHandle
    reached: viser.IcosphereHandle
    hand: viser.LineSegmentsHandle
    hand_tips: viser.PointCloudHandle
    workspace: viser.LineSegmentsHandle
    markers: list[viser.IcosphereHandle]
    frustum: viser.CameraFrustumHandle | None


class SceneView:
    """Builds the scene once and updates it from snapshots.

    server: the viser server.
    robot: the robot to draw (app.robot.display: Rethink's meshes or simple shapes, and
        the gripper's fingers).
    geometry: W and the camera in R.
    quality: ``--scene-quality`` (``app.config.SCENE_QUALITIES``): ``full`` keeps viser's
        lights, shadows and environment map and the robot's meshes as they are; ``light``
        and ``auto`` draw the shared scene light (no shadows, no environment map, the
        meshes with fewer triangles: ``app.ui.page.light_robot``), which a viewer of
        ``auto`` swaps for the full one when its page can draw it
        (``app.ui.page.scene_quality``).
    """

    def __init__(self, server: viser.ViserServer, robot: DisplayRobot,
                 geometry: SceneGeometry, quality: str = "full") -> None:
        self._server = server
        scene = server.scene
        scene.set_up_direction("+z")
        self.shared_quality = "full" if quality == "full" else "light"
        if self.shared_quality == "light":
            configure_lighting(scene, "light")
        self.framing = ViewFraming(server)  # the initial camera frames W beside the panel
        scene.add_grid("/floor", width=3.0, height=3.0, cell_size=0.25, position=(0.0, 0.0, -0.9))
        self._robot = robot
        light = self.shared_quality == "light" and robot.real_meshes
        urdf = ViserUrdf(server, light_urdf(robot.urdf) if light else robot.urdf,
                         root_node_name="/robot")
        self._full_robot: tuple[MeshNode, ...] | None = None if light else ()
        dummy = np.zeros((1, 2, 3))
        self.handles = SceneHandles(
            urdf=urdf,
            target=scene.add_icosphere("/target", radius=0.018, color=(230, 40, 40),
                                       visible=False),
            reached=scene.add_icosphere("/reached", radius=0.012, color=(40, 200, 60)),
            hand=scene.add_line_segments("/hand/bones", dummy, (240, 170, 60), thickness=0.006,
                                         visible=False),
            hand_tips=scene.add_point_cloud("/hand/joints", np.zeros((1, 3)),
                                            colors=(250, 120, 30), point_size=0.012,
                                            visible=False),
            workspace=scene.add_line_segments("/workspace/outline", dummy, (30, 90, 220),
                                              thickness=0.004),
            markers=[scene.add_icosphere(f"/workspace/marker_{i}", radius=0.01,
                                         color=(30, 90, 220)) for i in range(4)],
            frustum=None,
        )
        self._joint_count = len(robot.arm_joints)
        self._cfg_shown: np.ndarray | None = None  # skip the URDF's FK while the arm rests
        self.set_geometry(geometry)

    @property
    def full_robot(self) -> tuple[MeshNode, ...]:
        """The robot's full meshes as scene nodes of the shared robot's names, for a viewer
        that draws the full scene over the light shared one (empty when the shared robot
        is already full or has no meshes to simplify)."""
        if self._full_robot is None:
            self._full_robot = full_mesh_nodes(self._robot.urdf)
        return self._full_robot

    def set_geometry(self, geometry: SceneGeometry) -> None:
        """Redraw W and the camera (after a profile switch or a K_s change)."""
        h = self.handles
        c = np.asarray(geometry.workspace_corners_R, dtype=float).reshape(4, 3)
        h.workspace.points = np.stack([c, np.roll(c, -1, axis=0)], axis=1)
        for marker, corner in zip(h.markers, c):
            marker.position = corner
        self.framing.frame(c)
        mesh_faces = np.array([[0, 1, 2], [0, 2, 3]], dtype=np.uint32)
        self._server.scene.add_mesh_simple("/workspace/pane", c.astype(np.float32), mesh_faces,
                                           color=(120, 160, 240), opacity=0.25, side="double")
        if geometry.camera_position_R is not None and geometry.camera_wxyz_R is not None:
            h.frustum = self._server.scene.add_camera_frustum(
                "/camera", fov=geometry.camera_fov_rad, aspect=geometry.camera_aspect,
                scale=0.12, color=(60, 60, 60), position=geometry.camera_position_R,
                wxyz=geometry.camera_wxyz_R)

    def update(self, snap: StateSnapshot) -> None:
        """Move joints, target, reached point and the hand to ``snap``."""
        h = self.handles
        q = snap.robot.q
        if q.size == self._joint_count:
            cfg = self._robot.cfg(q, snap.gesture.gripper_closed)
            if self._cfg_shown is None or not np.array_equal(cfg, self._cfg_shown):
                h.urdf.update_cfg(cfg)
                self._cfg_shown = cfg
        h.reached.position = snap.robot.tool_R
        target = snap.robot.target_R if snap.robot.target_R is not None else snap.target_R
        if target is not None:
            h.target.position = target
            h.target.visible = True
        if snap.hand_R is not None and np.all(np.isfinite(snap.hand_R)):
            pts = np.asarray(snap.hand_R, dtype=np.float32)
            h.hand.points = pts[_EDGES]
            h.hand_tips.points = pts
            h.hand.visible = h.hand_tips.visible = True
        else:
            h.hand.visible = h.hand_tips.visible = False
