"""Shared pieces of the geometry tests: a simulated camera over a table, and a board drawn
into its image by a plane homography (pinhole, no distortion), so detections have a truth."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from app.geometry import Board, CameraCalibration, calibrate_camera, load_images, look_at

SIM_K = np.array([[1050.0, 0.0, 955.0], [0.0, 1052.0, 541.0], [0.0, 0.0, 1.0]])
SIM_DIST = np.array([0.06, -0.08, 0.0008, -0.0015, 0.0])
SIM_SIZE = (1920, 1080)


def sim_camera(dist: np.ndarray | None = None) -> CameraCalibration:
    """The simulated camera: a 1920×1080 Kinect-like camera, with distortion by default."""
    return CameraCalibration(K=SIM_K, dist=SIM_DIST if dist is None else dist,
                             image_size=SIM_SIZE)


def sim_pose() -> np.ndarray:
    """T_camera_plane of a camera 1 m above a 0.45 × 0.7 m table area, slightly tilted."""
    return look_at([0.20, 0.45, -1.0], [0.22, 0.33, 0.0], up=(0.05, -1.0, 0.0))


def render_board(board: Board, T_camera_plane: np.ndarray, K: np.ndarray = SIM_K,
                 size: tuple[int, int] = SIM_SIZE, px_per_m: float = 1200.0) -> np.ndarray:
    """(H, W, 3) uint8 BGR image of ``board`` at pose H → C seen by a distortion-free K."""
    margin = board.square_m
    w_m, h_m = board.size_m
    if board.kind == "chessboard":
        sheet_w, sheet_h = int(round((w_m + 2 * margin) * px_per_m)), int(round(
            (h_m + 2 * margin) * px_per_m))
        sheet = np.full((sheet_h, sheet_w), 255, np.uint8)
        s = board.square_m * px_per_m
        m = margin * px_per_m
        for j in range(board.rows + 1):
            for i in range(board.cols + 1):
                if (i + j) % 2 == 0:
                    x0, y0 = int(round(m + i * s)), int(round(m + j * s))
                    x1, y1 = int(round(m + (i + 1) * s)) - 1, int(round(m + (j + 1) * s)) - 1
                    cv2.rectangle(sheet, (x0, y0), (x1, y1), 0, -1)
        origin_m = margin + board.square_m      # first inner corner from the sheet's edge
    else:
        mpx = int(round(margin * px_per_m))
        sheet_w = int(round(w_m * px_per_m)) + 2 * mpx
        sheet_h = int(round(h_m * px_per_m)) + 2 * mpx
        sheet = board.cv_charuco_board().generateImage((sheet_w, sheet_h), marginSize=mpx)
        origin_m = margin + board.square_m
    # Sheet pixel (x, y) → board metres (centre of pixel convention) → camera pixel.
    A = np.array([[1 / px_per_m, 0, 0.5 / px_per_m - origin_m],
                  [0, 1 / px_per_m, 0.5 / px_per_m - origin_m], [0, 0, 1]])
    Rt = np.column_stack([T_camera_plane[:3, 0], T_camera_plane[:3, 1], T_camera_plane[:3, 3]])
    H = K @ Rt @ A
    image = cv2.warpPerspective(sheet, H, size, flags=cv2.INTER_LINEAR, borderValue=128)
    return cv2.cvtColor(image, cv2.COLOR_GRAY2BGR)


@pytest.fixture(scope="session")
def rig_images(testdata):
    """The 10 photos of the original rig, as (file name, BGR image)."""
    return load_images(testdata / "calibration" / "chessboard_9x6")


@pytest.fixture(scope="session")
def rig_calibration(rig_images):
    """Intrinsics of the original rig from its 10 photos (computed once per session)."""
    return calibrate_camera(rig_images, Board.chessboard(9, 6, 0.025))
