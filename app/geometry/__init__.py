"""Calibration and mapping: pixel → user workspace H → robot workspace W → robot frame R.

Each step is exact and reports its own error:

- :class:`Board` and :func:`calibrate_camera`: intrinsics from chessboard or ChArUco views.
- :class:`WorkspacePlane`: the table H; ``pixel_to_plane`` by undistortion and ray–plane
  intersection, ``point_covariance`` for the predicted error.
- :class:`WorkspaceMap`: H → W (the paper's scale K_s, plus rotation and offset, or affine).
- :func:`fit_robot_workspace` → :class:`RobotFit`: W → R with residuals and leave-one-out
  errors.
- :class:`CalibrationProfile`: the chain in one validated YAML file; ``HandMapper(profile)``
  gives the :class:`HandMapper` the pipeline calls.
- :class:`CalibrationSession`: one calibration's rules (duplicate views, tilted planes, the
  centred offset, assembling the profile), for the wizard and ``handsfree calibrate``.
"""

from __future__ import annotations

from app.geometry.board import ARUCO_DICTIONARIES, Board, BoardDetection, parse_length_m
from app.geometry.calibration_session import CalibrationSession
from app.geometry.camera import (
    CameraCalibration,
    CameraCalibrationConfig,
    Coverage,
    RejectedView,
    calibrate_camera,
    load_images,
)
from app.geometry.mapper import HandMapper
from app.geometry.master import PAPER_POINTS_M, WorkspaceMaster
from app.geometry.plane import WorkspacePlane, invert_rigid, look_at
from app.geometry.profile import SCHEMA_VERSION, CalibrationProfile, load_camera, save_camera
from app.geometry.robot_fit import FIT_METHODS, RobotFit, fit_robot_workspace
from app.geometry.workspace_map import WorkspaceMap

__all__ = [
    "ARUCO_DICTIONARIES",
    "Board",
    "BoardDetection",
    "CalibrationProfile",
    "CalibrationSession",
    "CameraCalibration",
    "CameraCalibrationConfig",
    "Coverage",
    "FIT_METHODS",
    "HandMapper",
    "RejectedView",
    "RobotFit",
    "SCHEMA_VERSION",
    "WorkspaceMap",
    "WorkspaceMaster",
    "PAPER_POINTS_M",
    "WorkspacePlane",
    "calibrate_camera",
    "fit_robot_workspace",
    "invert_rigid",
    "load_camera",
    "load_images",
    "look_at",
    "parse_length_m",
    "save_camera",
]
