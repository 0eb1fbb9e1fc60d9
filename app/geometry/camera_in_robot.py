"""Where the calibrated camera and W sit in R, for drawing them beside the robot.

The camera is calibrated against the table H; H reaches R only through the H → W map
(scaled by K_s) and the W → R fit, so its pose in R is the table pose lifted through both.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from app.geometry.mapper import HandMapper

if TYPE_CHECKING:
    from app.geometry.profile import CalibrationProfile


def workspace_corners_R(profile: CalibrationProfile, size_m: tuple[float, float]) -> np.ndarray:
    """(4, 3) W's corners (0, 0), (w, 0), (w, h), (0, h) [m] on W, mapped into R [m]."""
    w, h = size_m
    return HandMapper(profile).workspace_to_robot(
        np.array([[0, 0], [w, 0], [w, h], [0, h]], float))


def camera_pose_R(profile: CalibrationProfile) -> tuple[np.ndarray, np.ndarray]:
    """The camera's centre (3,) [m] in R and its orientation ``R_robot_camera`` (3, 3).

    The centre is lifted from H into W (its height scaled by K_s like the table's
    coordinates) and then into R; the rotation chains R ← W ← H ← camera and is made
    orthonormal again (an affine H → W map need not be a rotation).
    """
    mapper = HandMapper(profile)
    T_plane_camera = profile.plane.T_plane_camera
    centre_h = profile.plane.camera_center_h
    k = profile.workspace.scale
    xy_w = profile.workspace.plane_to_workspace(centre_h[:2].reshape(1, 2))[0]
    position_R = mapper.workspace_to_robot(np.array([[xy_w[0], xy_w[1], centre_h[2] * k]]))[0]
    T_rw = np.asarray(profile.robot.T_robot_workspace, float)
    R_wh = np.eye(3)
    R_wh[:2, :2] = profile.workspace.matrix[:2, :2] / k
    R_rc = T_rw[:3, :3] @ R_wh @ T_plane_camera[:3, :3]
    u, _, vt = np.linalg.svd(R_rc)
    return position_R, u @ vt
