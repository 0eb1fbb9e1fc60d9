"""Synthetic camera images of a calibration board at a known pose.

A board texture (a chessboard or a ChArUco board, drawn with OpenCV at a known scale) is
placed in the camera frame C by ``T_camera_board`` and imaged through a pinhole camera with
intrinsics ``K`` and OpenCV distortion ``dist``: every output pixel is undistorted to a ray,
the ray is intersected exactly with the board plane, and the texture is sampled there
(``cv2.remap``, with supersampling against aliasing). Since the truth (K, dist, pose) is
known, calibration code can be checked against it.

Board frame: x along the columns, y along the rows, z out of the printed face *into* the
table (OpenCV's convention: the camera looks at the face along +z of the board).
Coordinates are those of :class:`app.geometry.Board`'s object points, in [m].

The demo source (:class:`app.sim.DemoSource`) draws it into its table image with
``source.add_overlay(board_overlay(board, T_camera_board))``.

Use::

    from app.sim.board_render import render_board, BoardScene, SimCamera
    from app.sim.board_poses import look_at_board, calibration_poses
    image = render_board(board, K, dist, (1280, 720), look_at_board(board, eye_m=(0.1, 0.06, -0.6)))
    scene = BoardScene(board, SimCamera(K, dist, (1280, 720)),
                       calibration_poses(board, K, (1280, 720)))
    frame = scene()          # the newest BGR image, as a frame callable
"""

from __future__ import annotations

import threading
import time
from collections.abc import Sequence
from dataclasses import dataclass

import cv2
import numpy as np

from app.errors import InvalidInputError
from app.transform import Transform

__all__ = [
    "BoardTexture",
    "BoardScene",
    "SceneLook",
    "SimCamera",
    "board_texture",
    "render_board",
    "board_overlay",
    "board_layer",
    "BoardLayer",
    "master_texture",
]


@dataclass(frozen=True)
class BoardTexture:
    """A printed board as an image with its metric placement.

    image: (Ht, Wt) uint8 grey levels of the printed sheet, white margin included.
    origin_m: (2,) board coordinates (x, y) in [m] of the texture's top-left pixel corner.
    px_per_m: texture resolution in [px/m].
    """

    image: np.ndarray
    origin_m: np.ndarray
    px_per_m: float

    @property
    def extent_m(self) -> tuple[float, float, float, float]:
        """(x_min, y_min, x_max, y_max) of the sheet in board coordinates, [m]."""
        h, w = self.image.shape[:2]
        x0, y0 = (float(v) for v in self.origin_m)
        return x0, y0, x0 + w / self.px_per_m, y0 + h / self.px_per_m


def board_texture(board, px_per_square: int = 48, margin_squares: float = 1.0) -> BoardTexture:
    """Draw ``board`` (an :class:`app.geometry.Board`) as a printed sheet.

    px_per_square: texture pixels per board square.
    margin_squares: white margin around the pattern, in squares (a chessboard needs one to
        be detected).
    """
    square_m = float(board.square_m)
    ppm = px_per_square / square_m
    margin = int(round(margin_squares * px_per_square))
    if board.kind == "chessboard":
        # Inner corners cols × rows: squares (cols + 1) × (rows + 1); the first inner corner
        # is the board origin, so the pattern starts one square before it.
        n_x, n_y = int(board.cols) + 1, int(board.rows) + 1
        yy, xx = np.mgrid[0:n_y * px_per_square, 0:n_x * px_per_square]
        dark = ((xx // px_per_square + yy // px_per_square) % 2) == 0
        pattern = np.where(dark, 0, 255).astype(np.uint8)
        pattern_origin = np.array([-square_m, -square_m])
    elif board.kind == "charuco":
        # OpenCV's board has its origin at the sheet's corner; Board's is corner 0.
        n_x, n_y = int(board.cols), int(board.rows)
        pattern = board.cv_charuco_board().generateImage(
            (n_x * px_per_square, n_y * px_per_square), marginSize=0, borderBits=1)
        pattern_origin = np.array([-square_m, -square_m])
    else:
        raise InvalidInputError(f"cannot draw a board of kind {board.kind!r}; "
                                "valid choices: chessboard, charuco")
    sheet = cv2.copyMakeBorder(pattern, margin, margin, margin, margin,
                               cv2.BORDER_CONSTANT, value=255)
    origin = pattern_origin - margin / ppm
    return BoardTexture(image=sheet, origin_m=origin.astype(float), px_per_m=ppm)


def master_texture(master, px_per_mm: float = 4.0, margin_mm: float = 60.0) -> BoardTexture:
    """The printed workspace master (:class:`app.geometry.master.WorkspaceMaster`) as a
    texture, drawn by :func:`app.geometry.boards.master_sheet`; coordinates are the
    master's H (origin at marker 0's centre, y up the sheet, z up out of the table), in
    [m]. Pass it as ``texture=`` to :func:`render_board` / :func:`board_layer` (their
    ``board`` is then unused) with the pose ``T_camera_plane`` of that H."""
    from app.geometry.boards import master_sheet, rasterize

    page = rasterize(master_sheet(master, margin_mm=margin_mm), px_per_mm)
    x_min, y_min, _, _ = master.extent_m()
    # The page runs y down; texture rows must grow with H's y, which runs up the page.
    origin = np.array([x_min - margin_mm / 1e3, y_min - margin_mm / 1e3])
    return BoardTexture(image=np.ascontiguousarray(page[::-1]), origin_m=origin,
                        px_per_m=px_per_mm * 1e3)


def check_camera(K: np.ndarray, dist: np.ndarray, image_size: Sequence[int]):
    K = np.asarray(K, dtype=float)
    dist = np.asarray(dist, dtype=float).reshape(-1)
    if K.shape != (3, 3) or not np.all(np.isfinite(K)):
        raise InvalidInputError(f"K must be a finite 3×3 matrix, got shape {K.shape}")
    if dist.size not in (4, 5, 8, 12, 14):
        raise InvalidInputError(f"dist must have 4, 5, 8, 12 or 14 coefficients, got {dist.size}")
    w, h = (int(v) for v in image_size)
    if w <= 0 or h <= 0:
        raise InvalidInputError(f"image_size must be (width, height) > 0 in [px], got {image_size}")
    return K, dist, (w, h)


class _RayCache:
    """Undistorted rays of every (supersampled) pixel of one camera; pose independent."""

    def __init__(self, K: np.ndarray, dist: np.ndarray, image_size: tuple[int, int],
                 supersample: int):
        w, h = image_size
        s = supersample
        us = (np.arange(w * s, dtype=np.float64) + 0.5) / s - 0.5
        vs = (np.arange(h * s, dtype=np.float64) + 0.5) / s - 0.5
        uu, vv = np.meshgrid(us, vs)
        pts = np.stack([uu.ravel(), vv.ravel()], axis=1).reshape(-1, 1, 2)
        criteria = (cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, 40, 1e-12)
        xy = cv2.undistortPoints(pts, K, dist, None, None, None, criteria).reshape(h * s, w * s, 2)
        self.rays = np.dstack([xy, np.ones((h * s, w * s))])  # (h·s, w·s, 3), z = 1


@dataclass(frozen=True)
class BoardLayer:
    """The board as it appears in one camera image, ready to composite over any background.

    printed: (H, W) float32 grey level of the sheet in [0, 255] where it covers the pixel.
    coverage: (H, W) float32 in [0, 1], how much of each pixel the sheet covers.
    """

    printed: np.ndarray
    coverage: np.ndarray

    def composite(self, background: np.ndarray, *, noise_std: float = 0.0,
                  seed: int = 0) -> np.ndarray:
        """The layer over ``background`` (H, W, 3) uint8 BGR; returns a new uint8 image."""
        h, w = self.coverage.shape
        bg = np.asarray(background)
        if bg.shape != (h, w, 3):
            raise InvalidInputError(f"background must be ({h}, {w}, 3) BGR, got {bg.shape}")
        a = self.coverage[..., None]
        out = bg.astype(np.float32) * (1.0 - a) + self.printed[..., None] * a
        if noise_std > 0:
            out += np.random.default_rng(seed).normal(0.0, noise_std, out.shape)
        return np.clip(np.rint(out), 0, 255).astype(np.uint8)


def board_layer(board, K: np.ndarray, dist: np.ndarray, image_size: Sequence[int],
                T_camera_board: np.ndarray, *, texture: BoardTexture | None = None,
                supersample: int = 2, _rays: _RayCache | None = None) -> BoardLayer:
    """Where and how ``board`` at ``T_camera_board`` shows in the camera (K, dist).

    K: (3, 3) intrinsics in [px]; dist: OpenCV distortion coefficients (k1 k2 p1 p2 k3…).
    image_size: (width, height) in [px].
    T_camera_board: (4, 4) maps board coordinates [m] into the camera frame C [m].
    supersample: rays per pixel along each axis (anti-aliasing).
    """
    K, dist, (w, h) = check_camera(K, dist, image_size)
    T = np.asarray(T_camera_board, dtype=float)
    if T.shape != (4, 4) or not np.all(np.isfinite(T)):
        raise InvalidInputError(f"T_camera_board must be a finite 4×4 matrix, got {T.shape}")
    tex = texture if texture is not None else board_texture(board)
    rays = (_rays if _rays is not None else _RayCache(K, dist, (w, h), supersample)).rays
    R, t = T[:3, :3], T[:3, 3]
    normal = R[:, 2]
    denom = rays @ normal
    with np.errstate(divide="ignore", invalid="ignore"):
        depth = (normal @ t) / denom  # (h·s, w·s) ray parameter; z-depth since ray z = 1
    in_front = np.isfinite(depth) & (depth > 0)
    points_c = rays * np.where(in_front, depth, 0.0)[..., None]
    board_xy = Transform(T).inverse().apply(points_c)  # (h·s, w·s, 3) in the board frame
    map_x = ((board_xy[..., 0] - tex.origin_m[0]) * tex.px_per_m - 0.5).astype(np.float32)
    map_y = ((board_xy[..., 1] - tex.origin_m[1]) * tex.px_per_m - 0.5).astype(np.float32)
    map_x[~in_front] = -1e6
    sheet: np.ndarray = cv2.remap(tex.image, map_x, map_y, cv2.INTER_LINEAR,
                      borderMode=cv2.BORDER_CONSTANT, borderValue=0).astype(np.float32)
    mask: np.ndarray = cv2.remap(np.full(tex.image.shape, 255, np.uint8), map_x, map_y, cv2.INTER_LINEAR,
                     borderMode=cv2.BORDER_CONSTANT, borderValue=0).astype(np.float32) / 255.0
    if rays.shape[1] != w:
        sheet = cv2.resize(sheet, (w, h), interpolation=cv2.INTER_AREA)
        mask = cv2.resize(mask, (w, h), interpolation=cv2.INTER_AREA)
    # Print on paper: black ink ≈ 30, paper ≈ 225 grey levels. ``sheet`` is already
    # weighted by coverage (black outside), so divide it out where the sheet is partial.
    with np.errstate(divide="ignore", invalid="ignore"):
        ink = np.where(mask > 1e-6, sheet / np.maximum(mask, 1e-6), 0.0)
    printed = (30.0 + ink * (195.0 / 255.0)).astype(np.float32)
    return BoardLayer(printed=printed, coverage=mask.astype(np.float32))


def render_board(board, K: np.ndarray, dist: np.ndarray, image_size: Sequence[int],
                 T_camera_board: np.ndarray, *, background: np.ndarray | None = None,
                 texture: BoardTexture | None = None, supersample: int = 2,
                 noise_std: float = 0.0, seed: int = 0, _rays: _RayCache | None = None
                 ) -> np.ndarray:
    """Image of ``board`` at pose ``T_camera_board`` seen by the camera (K, dist).

    Arguments as :func:`board_layer`; background: (height, width, 3) uint8 BGR image behind
    the board, a grey table if None; noise_std: standard deviation in grey levels of added
    Gaussian pixel noise. Returns (height, width, 3) uint8 BGR.
    """
    layer = board_layer(board, K, dist, image_size, T_camera_board, texture=texture,
                        supersample=supersample, _rays=_rays)
    h, w = layer.coverage.shape
    bg = np.full((h, w, 3), (96, 110, 120), np.uint8) if background is None else background
    return layer.composite(bg, noise_std=noise_std, seed=seed)


@dataclass(frozen=True, eq=False)
class SimCamera:
    """A simulated camera, checked on construction.

    K: (3, 3) camera matrix in [px]. dist: OpenCV distortion (4, 5, 8, 12 or 14
    coefficients). image_size: (width, height) in [px].
    """

    K: np.ndarray
    dist: np.ndarray
    image_size: tuple[int, int]

    def __post_init__(self) -> None:
        K, dist, size = check_camera(self.K, self.dist, self.image_size)
        object.__setattr__(self, "K", K)
        object.__setattr__(self, "dist", dist)
        object.__setattr__(self, "image_size", size)


@dataclass(frozen=True, eq=False)
class SceneLook:
    """How a :class:`BoardScene` looks.

    hold_s: the board moves to the next pose by itself every ``hold_s`` [s]; None: only
        when told. noise_std: Gaussian pixel noise in grey levels. background: (height,
        width, 3) uint8 BGR image behind the board, a grey table if None.
    """

    hold_s: float | None = None
    noise_std: float = 1.0
    background: np.ndarray | None = None


class BoardScene:
    """A frame callable: the board held at one of ``poses`` in front of a simulated camera.

    The pose shown is ``poses[pose_index]``; set ``pose_index`` (or call :meth:`advance`) to
    move the board, or give ``look.hold_s`` to have it move by itself. Images are rendered
    once per pose and cached. Thread safe.

    board: an :class:`app.geometry.Board`. camera: the camera that sees it. poses: list of
    (4, 4) T_camera_board. look: hold, noise and background (:class:`SceneLook`).
    """

    def __init__(self, board, camera: SimCamera, poses: Sequence[np.ndarray],
                 look: SceneLook | None = None):
        look = look or SceneLook()
        self.K, self.dist, self.image_size = camera.K, camera.dist, camera.image_size
        if len(poses) == 0:
            raise InvalidInputError("BoardScene needs at least one pose")
        self.board = board
        self._poses = [np.asarray(T, dtype=float) for T in poses]
        self._texture = board_texture(board)
        self._rays = _RayCache(self.K, self.dist, self.image_size, supersample=2)
        self._cache: dict[int, np.ndarray] = {}
        self._lock = threading.Lock()
        self._index = 0
        self._hold_s = look.hold_s
        self._t0 = time.monotonic()
        self._noise_std = look.noise_std
        self._background = look.background
        self.visible = True

    @property
    def poses(self) -> list[np.ndarray]:
        """The poses T_camera_board, (4, 4) each."""
        return list(self._poses)

    @property
    def pose_index(self) -> int:
        """Index of the pose shown now."""
        if self._hold_s:
            return int((time.monotonic() - self._t0) / self._hold_s) % len(self._poses)
        return self._index

    @pose_index.setter
    def pose_index(self, index: int) -> None:
        if not 0 <= index < len(self._poses):
            raise InvalidInputError(f"pose_index {index} out of range 0..{len(self._poses) - 1}")
        self._index = int(index)

    def advance(self) -> int:
        """Show the next pose; returns its index."""
        self._index = (self._index + 1) % len(self._poses)
        return self._index

    @property
    def T_camera_board(self) -> np.ndarray:
        """(4, 4) pose of the board shown now."""
        return self._poses[self.pose_index].copy()

    def __call__(self) -> np.ndarray:
        """The current image, (height, width, 3) uint8 BGR (a copy)."""
        with self._lock:
            i = self.pose_index
            if not self.visible:
                w, h = self.image_size
                key = -1
                if key not in self._cache:
                    self._cache[key] = np.full((h, w, 3), (96, 110, 120), np.uint8)
                return self._cache[key].copy()
            if i not in self._cache:
                self._cache[i] = render_board(
                    self.board, self.K, self.dist, self.image_size, self._poses[i],
                    texture=self._texture, noise_std=self._noise_std, seed=i,
                    background=self._background, _rays=self._rays)
            return self._cache[i].copy()


def board_overlay(board, T_camera_board: np.ndarray, *, dist: np.ndarray | None = None,
                  noise_std: float = 0.0):
    """An overlay for the demo source: draws ``board`` at ``T_camera_board`` (4, 4) [m].

    Returns ``overlay(image, rig)``, which draws the board in place into the (H, W, 3)
    uint8 BGR ``image`` through the rig's camera (``rig.K``, ``rig.image_size``; ``dist``
    zeros unless given), over what the image already shows. The board's layer is rendered
    once and then only composited (a few ms per frame). Add it with
    ``DemoSource.add_overlay`` and remove it with ``DemoSource.remove_overlay``.
    """
    T = np.asarray(T_camera_board, dtype=float).copy()
    d = np.zeros(5) if dist is None else np.asarray(dist, dtype=float)
    cache: dict[bytes, BoardLayer] = {}
    lock = threading.Lock()

    def overlay(image: np.ndarray, rig) -> None:
        K = np.asarray(rig.K, dtype=float)
        key = K.tobytes() + np.asarray(rig.image_size).tobytes()
        with lock:
            if key not in cache:
                cache.clear()
                cache[key] = board_layer(board, K, d, rig.image_size, T)
            layer = cache[key]
        image[:] = layer.composite(image, noise_std=noise_std)

    return overlay
