"""Poses ``T_camera_board`` (4, 4) for imaging a calibration board: looked at from a point,
varied views that cover the image, and a board lying on a table.

Board frame as in :mod:`app.sim.board_render` (x along the columns, y along the rows, z into
the table), in [m].
"""

from __future__ import annotations

from collections.abc import Sequence

import cv2
import numpy as np

from app.errors import InvalidInputError
from app.sim.board_render import check_camera
from app.transform import Transform


def _board_center(board) -> np.ndarray:
    pts = np.asarray(board.object_points(), dtype=float).reshape(-1, 3)
    return 0.5 * (pts.min(axis=0) + pts.max(axis=0))


def look_at_board(board, eye_m: Sequence[float], target_m: Sequence[float] | None = None,
            up: Sequence[float] = (0.0, -1.0, 0.0)) -> np.ndarray:
    """T_camera_board (4, 4) for a camera at ``eye_m`` looking at ``target_m``.

    eye_m: (3,) camera centre in board coordinates [m] (z < 0 is in front of the face).
    target_m: (3,) point looked at in board coordinates [m]; the board's centre if None.
    up: (3,) board direction that appears up in the image.
    """
    eye = np.asarray(eye_m, dtype=float)
    target = _board_center(board) if target_m is None else np.asarray(target_m, dtype=float)
    z = target - eye
    z /= np.linalg.norm(z)
    x = np.cross(z, -np.asarray(up, dtype=float))
    if np.linalg.norm(x) < 1e-9:
        raise InvalidInputError("look_at_board: the viewing direction is parallel to 'up'")
    x /= np.linalg.norm(x)
    y = np.cross(z, x)
    R_board_camera = np.stack([x, y, z], axis=1)
    T = np.eye(4)
    T[:3, :3] = R_board_camera.T
    T[:3, 3] = -R_board_camera.T @ eye
    return T


def _pattern_outline(board, samples: int = 9) -> np.ndarray:
    """(4·samples, 3) points along the printed squares' outline, board frame, [m]."""
    sq = float(board.square_m)
    w, h = board.size_m
    s = np.linspace(0.0, 1.0, samples)
    x0, y0 = -sq, -sq
    edges = [np.column_stack([x0 + s * w, np.full_like(s, y0)]),
             np.column_stack([x0 + s * w, np.full_like(s, y0 + h)]),
             np.column_stack([np.full_like(s, x0), y0 + s * h]),
             np.column_stack([np.full_like(s, x0 + w), y0 + s * h])]
    xy = np.vstack(edges)
    return np.column_stack([xy, np.zeros(len(xy))])


def _fully_visible(board, K, dist, image_size, T, margin_px: float) -> bool:
    pts = _pattern_outline(board)
    pc = Transform(T).apply(pts)
    if np.any(pc[:, 2] <= 0.05):
        return False
    uv, _ = cv2.projectPoints(pts, cv2.Rodrigues(T[:3, :3])[0], T[:3, 3], K, dist)
    uv = uv.reshape(-1, 2)
    w, h = image_size
    return bool(np.all((uv >= margin_px) & (uv <= np.array([w, h]) - margin_px)))


def calibration_poses(board, K: np.ndarray, image_size: Sequence[int], n: int = 12, *,
                      dist: np.ndarray | None = None, seed: int = 0,
                      max_tilt_rad: float = 0.6) -> list[np.ndarray]:
    """``n`` varied board poses (T_camera_board, (4, 4)) that cover the image.

    The board is tilted by up to ``max_tilt_rad`` [rad] about random axes and placed so its
    centre visits a spread of image positions, always fully in view.
    """
    K, dist_arr, size = check_camera(K, np.zeros(5) if dist is None else dist, image_size)
    rng = np.random.default_rng(seed)
    w, h = size
    pts = np.asarray(board.object_points(), dtype=float).reshape(-1, 3)
    span = float(np.linalg.norm(pts.max(axis=0) - pts.min(axis=0)))
    # Distance at which the board spans about half the image width.
    base_depth = K[0, 0] * span / (0.55 * w)
    center = _board_center(board)
    poses: list[np.ndarray] = []
    attempts = 0
    while len(poses) < n:
        attempts += 1
        if attempts > 200 * n:
            raise InvalidInputError("calibration_poses: could not place the board in view; "
                                    "use a smaller board or a wider camera")
        axis = rng.normal(size=3)
        axis[2] = 0.0
        axis /= np.linalg.norm(axis)
        angle = rng.uniform(0.15, max_tilt_rad)
        spin = cv2.Rodrigues(np.array([0.0, 0.0, rng.uniform(-0.4, 0.4)]))[0]
        R = cv2.Rodrigues(axis * angle)[0] @ spin
        depth = base_depth * rng.uniform(0.8, 1.25)
        uv = np.array([rng.uniform(0.25, 0.75) * w, rng.uniform(0.25, 0.75) * h])
        ray = np.linalg.solve(K, np.array([uv[0], uv[1], 1.0]))
        T = np.eye(4)
        T[:3, :3] = R
        T[:3, 3] = ray * depth - R @ center
        if _fully_visible(board, K, dist_arr, size, T, margin_px=0.04 * w):
            poses.append(T)
    return poses


def table_pose(board, K: np.ndarray, image_size: Sequence[int], *, tilt_rad: float = 0.35,
               yaw_rad: float = 0.1, fill: float = 0.6) -> np.ndarray:
    """T_camera_board (4, 4) of a board lying on a table seen obliquely from above.

    tilt_rad: angle in [rad] between the optical axis and the table normal.
    yaw_rad: rotation in [rad] of the board about the table normal.
    fill: fraction of the image width the board spans.
    """
    K, _, (w, _h) = check_camera(K, np.zeros(5), image_size)
    pts = np.asarray(board.object_points(), dtype=float).reshape(-1, 3)
    span = float(np.linalg.norm(pts.max(axis=0) - pts.min(axis=0)))
    depth = K[0, 0] * span / (fill * w)
    R = cv2.Rodrigues(np.array([tilt_rad, 0.0, 0.0]))[0] @ cv2.Rodrigues(
        np.array([0.0, 0.0, yaw_rad]))[0]
    T = np.eye(4)
    T[:3, :3] = R
    T[:3, 3] = np.array([0.0, 0.0, depth]) - R @ _board_center(board)
    return T
