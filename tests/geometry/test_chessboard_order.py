"""A plain chessboard's H does not turn 180° from one capture to the next.

OpenCV reads a chessboard's corner grid from either end: ``findChessboardCorners`` and
``findChessboardCornersSB`` read the same view from opposite ends, and on a board that
looks the same turned (``nx + ny`` even) either one's reading turns with the view. H (and
W with it) would then turn around the table's normal and the robot move mirrored.
Real OpenCV on views rendered by ``app.sim.board_render``.
"""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from app.config import DEFAULT_PROFILE
from app.geometry import Board, CalibrationProfile, CameraCalibration, WorkspacePlane, look_at
from app.geometry.board import chessboard_order
from app.sim.board_render import render_board

K = np.array([[600.0, 0.0, 320.0], [0.0, 600.0, 180.0], [0.0, 0.0, 1.0]])
SIZE = (640, 360)
CAMERA = CameraCalibration(K=K, dist=np.zeros(5), image_size=SIZE)
PROBES_PX = np.array([[320.0, 180.0], [200.0, 120.0], [450.0, 250.0]])


def _view(board: Board, roll_deg: float) -> tuple[np.ndarray, np.ndarray]:
    """A rendered view of ``board`` lying on the table, the camera above it rolled by
    ``roll_deg`` [deg]; and the true T_camera_board (4, 4)."""
    a = np.radians(roll_deg)
    w, h = (board.corner_grid[0] - 1) * board.square_m, (board.corner_grid[1] - 1) * board.square_m
    T = look_at([w / 2 + 0.03, h / 2 - 0.02, -0.6], [w / 2, h / 2, 0.0],
                up=(np.sin(a), -np.cos(a), 0.0))
    return render_board(board, K, np.zeros(5), SIZE, T), T


def _turned(T_camera_board: np.ndarray, board: Board) -> np.ndarray:
    """The same board read from its other end: H turned 180° about its normal, origin at
    the last corner."""
    nx, ny = board.corner_grid
    T_board_turned = np.diag([-1.0, -1.0, 1.0, 1.0])
    T_board_turned[:2, 3] = [(nx - 1) * board.square_m, (ny - 1) * board.square_m]
    return T_camera_board @ T_board_turned


def _raw_readings(gray: np.ndarray, grid: tuple[int, int]) -> list[np.ndarray]:
    """Both OpenCV detectors' corners (refined to sub-pixel), each also read from the
    other end (N, 2) [px]."""
    flags = cv2.CALIB_CB_ADAPTIVE_THRESH | cv2.CALIB_CB_NORMALIZE_IMAGE
    ok, classic = cv2.findChessboardCorners(gray, grid, flags=flags)
    ok_sb, sb = cv2.findChessboardCornersSB(gray, grid, flags=cv2.CALIB_CB_NORMALIZE_IMAGE)
    assert ok and ok_sb, "both detectors must find the rendered board"
    criteria = (cv2.TERM_CRITERIA_EPS + cv2.TERM_CRITERIA_MAX_ITER, 60, 1e-4)
    out = []
    for corners in (classic, sb):
        c = cv2.cornerSubPix(gray, corners.astype(np.float32), (5, 5), (-1, -1), criteria)
        c = c.reshape(-1, 2).astype(np.float64)
        out += [c, c[::-1].copy()]
    return out


def test_every_reading_of_a_9x6_view_gives_the_same_H_and_W():
    board = Board.chessboard(9, 6, 0.025)
    workspace = CalibrationProfile.load(DEFAULT_PROFILE).workspace
    for roll in (0.0, 90.0, 200.0):
        image, truth = _view(board, roll)
        gray = cv2.cvtColor(image, cv2.COLOR_BGR2GRAY)
        xy = board.object_points()[:, :2]
        fitted = WorkspacePlane.from_board(CAMERA, image, board)
        np.testing.assert_allclose(fitted.T_camera_plane, truth, atol=1e-2)
        w_fitted = workspace.plane_to_workspace(fitted.pixel_to_plane(PROBES_PX))
        for corners in _raw_readings(gray, board.corner_grid):
            plane = WorkspacePlane.from_points(CAMERA, chessboard_order(gray, corners, (9, 6)), xy)
            np.testing.assert_allclose(plane.T_camera_plane, fitted.T_camera_plane, atol=1e-3)
            w = workspace.plane_to_workspace(plane.pixel_to_plane(PROBES_PX))
            np.testing.assert_allclose(w, w_fitted, atol=1e-4)   # 0.1 mm on W


def test_the_view_the_fallback_detector_reads_gives_the_same_H(monkeypatch):
    """A frame where ``findChessboardCorners`` fails and ``findChessboardCornersSB`` finds
    the board (blur, glare) must not give H turned around."""
    board = Board.chessboard(9, 6, 0.025)
    image, truth = _view(board, 20.0)
    first = WorkspacePlane.from_board(CAMERA, image, board, z_up=True)
    monkeypatch.setattr(cv2, "findChessboardCorners", lambda *a, **k: (False, None))
    fallback = WorkspacePlane.from_board(CAMERA, image, board, z_up=True)
    np.testing.assert_allclose(fallback.T_camera_plane, first.T_camera_plane, atol=1e-3)


@pytest.mark.parametrize("grid", [(8, 6), (9, 6)], ids=["symmetric-8x6", "9x6"])
def test_with_the_plane_in_use_H_keeps_its_orientation_at_every_roll(grid):
    """An 8 × 6 board looks the same turned 180°: alone, a view gives the reading whose
    first corner is nearer the image's top-left, which turns with the camera's roll; with
    the plane in use (``near``) H keeps that plane's axes, on any board."""
    board = Board.chessboard(*grid, 0.025)
    readings = set()
    for roll in range(0, 360, 45):
        image, truth = _view(board, roll)
        in_use = WorkspacePlane.from_pose(CAMERA, truth)
        kept = WorkspacePlane.from_board(CAMERA, image, board, near=in_use)
        np.testing.assert_allclose(kept.T_camera_plane, truth, atol=1e-2, err_msg=f"{roll}°")
        turned = WorkspacePlane.from_pose(CAMERA, _turned(truth, board))
        turned_kept = WorkspacePlane.from_board(CAMERA, image, board, near=turned)
        np.testing.assert_allclose(turned_kept.T_camera_plane, turned.T_camera_plane,
                                   atol=1e-2, err_msg=f"{roll}°")
        alone = WorkspacePlane.from_board(CAMERA, image, board)
        first_px = alone.plane_to_pixel(np.zeros((1, 2)))[0]
        last_px = alone.plane_to_pixel(board.object_points()[-1:, :2])[0]
        if (board.cols + board.rows) % 2 == 0:
            assert first_px.sum() < last_px.sum(), f"{roll}°: first corner not nearer top-left"
        readings.add(bool(np.allclose(alone.T_camera_plane, truth, atol=1e-2)))
    # the symmetric board's lone reading turns with the roll; the 9 × 6 one's never does
    assert readings == ({True, False} if grid == (8, 6) else {True})
