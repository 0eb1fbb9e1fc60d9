"""Common pieces of the geometry tests: a simulated camera over a table, and a board drawn
into its image by a plane homography (pinhole, no distortion), so detections have a truth."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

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


@dataclass(frozen=True)
class ChessboardViews:
    """A set of 9×6 chessboard views (25 mm squares) and the camera that took them.

    images: [(file name, BGR image)]; folder: where they lie as files.
    K: (3, 3) the true (synthetic) or published (rig) intrinsics in [px]; rel_f: relative
    tolerance on fx, fy; abs_c_px: tolerance on cx, cy in [px]; max_rms_px: the fit's
    expected ceiling; tight_rms_px: a per-view threshold that must drop some views.
    """

    images: list[tuple[str, np.ndarray]]
    folder: Path
    K: np.ndarray
    rel_f: float
    abs_c_px: float
    max_rms_px: float
    tight_rms_px: float


CHESSBOARD = Board.chessboard(9, 6, 0.025)
SYNTH_POSES = [(-0.22, -0.08, 0.35, 0.0), (0.22, -0.1, -0.35, 0.1), (0.0, 0.18, 0.3, -0.1),
               (-0.18, 0.16, -0.3, 0.2), (0.2, 0.14, 0.4, -0.2), (0.0, -0.16, -0.4, 0.15),
               (-0.1, 0.0, 0.25, -0.15), (0.12, 0.04, -0.25, 0.05), (0.05, -0.05, 0.45, 0.3),
               (-0.05, 0.08, -0.45, -0.3)]
"""(dx [m], dy [m], tilt, roll) of the synthetic camera around a board 0.6 m away."""


def synthetic_chessboard_images() -> list[tuple[str, np.ndarray]]:
    """10 rendered 1920×1080 views of the 9×6 board by the distortion-free camera SIM_K,
    spread over the image like a person waving a board in front of the rig."""
    views = []
    cx, cy = CHESSBOARD.size_m[0] / 2, CHESSBOARD.size_m[1] / 2
    for k, (dx, dy, tilt, roll) in enumerate(SYNTH_POSES):
        eye = [cx + dx, cy + dy, -0.6]
        target = [cx + tilt * 0.25, cy - tilt * 0.15, 0.0]
        image = render_board(CHESSBOARD, look_at(eye, target, up=(roll, -1.0, 0.0)),
                             px_per_m=2400.0)
        views.append((f"synth{k:02d}.png", image))
    return views


@pytest.fixture(scope="session")
def synthetic_views(tmp_path_factory) -> ChessboardViews:
    """The synthetic views, also written as PNG files (for the command-line tests)."""
    images = synthetic_chessboard_images()
    folder = tmp_path_factory.mktemp("chessboard_9x6_synthetic")
    for name, image in images:
        cv2.imwrite(str(folder / name), image)
    return ChessboardViews(images=images, folder=folder, K=SIM_K, rel_f=5e-3, abs_c_px=5.0,
                           max_rms_px=0.2, tight_rms_px=0.07)


@pytest.fixture(scope="session")
def rig_views(rig_photos_dir) -> ChessboardViews:
    """The original rig's 10 photos; K as the original published it (cy unflipped)."""
    K = np.array([[1063.14, 0.0, 962.2], [0.0, 1064.50, 538.5], [0.0, 0.0, 1.0]])
    return ChessboardViews(images=load_images(rig_photos_dir), folder=rig_photos_dir, K=K,
                           rel_f=0.01, abs_c_px=10.0, max_rms_px=0.2, tight_rms_px=0.12)


@pytest.fixture(scope="session", params=["synthetic", "rig"])
def chessboard_views(request) -> ChessboardViews:
    """Every chessboard test runs on the synthetic views (always) and the rig's photos
    (where ``HANDSFREE_RIG_PHOTOS`` names them)."""
    return request.getfixturevalue(f"{request.param}_views")


@pytest.fixture(scope="session")
def chessboard_calibration(chessboard_views) -> CameraCalibration:
    """Intrinsics from all views of the set (computed once per session and set)."""
    return calibrate_camera(chessboard_views.images, CHESSBOARD)
