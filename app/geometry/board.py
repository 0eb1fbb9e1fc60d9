"""Calibration boards: a plain chessboard or a ChArUco board, their geometry and detection.

Board frame: origin at the first inner corner, x along the columns, y along the rows,
z = x × y (so, for a board lying face up, z points into the table); all lengths in [m].
A board lying on the table defines the user workspace H this way, or, with its y-axis
reversed so that z points up, by ``WorkspacePlane.from_board(..., z_up=True)``.
"""

from __future__ import annotations

import re
from dataclasses import dataclass

import cv2
import numpy as np

from app.checks import Bound, check_ranges
from app.errors import ConfigError, InvalidInputError, choices_message

ARUCO_DICTIONARIES: tuple[str, ...] = tuple(
    sorted(name for name in dir(cv2.aruco) if name.startswith("DICT_") and name.upper() == name)
)
"""Names of OpenCV's predefined ArUco dictionaries ("DICT_5X5_100", …)."""

BOARD_KINDS = ("chessboard", "charuco")


@dataclass(frozen=True)
class BoardDetection:
    """Corners of a board found in one image.

    image_px: (N, 2) float64, sub-pixel corner positions (u, v) in [px].
    object_m: (N, 3) float64, the same corners in the board frame in [m] (z = 0).
    ids: (N,) int, corner indices into :meth:`Board.object_points`.
    sharpness_px: estimated edge width in [px] around the corners (≈ 2.5 × the blur
        sigma); a sharp image gives 1.5–2.5 px.
    """

    image_px: np.ndarray
    object_m: np.ndarray
    ids: np.ndarray
    sharpness_px: float


@dataclass(frozen=True)
class Board:
    """A planar calibration target.

    kind: "chessboard" or "charuco".
    cols, rows: chessboard: inner corners along x and y; ChArUco: squares along x and y.
    square_m: side of one square in [m].
    marker_m: ChArUco only: side of one ArUco marker in [m].
    dictionary: ChArUco only: OpenCV dictionary name, one of :data:`ARUCO_DICTIONARIES`.
    """

    kind: str
    cols: int
    rows: int
    square_m: float
    marker_m: float = 0.0
    dictionary: str = ""

    def __post_init__(self) -> None:
        if self.kind not in BOARD_KINDS:
            raise ConfigError(choices_message("board kind", self.kind, BOARD_KINDS))
        least = 2 if self.kind == "chessboard" else 3
        if int(self.cols) < least or int(self.rows) < least:
            raise ConfigError(
                f"{self.kind} needs at least {least}×{least} "
                f"{'inner corners' if self.kind == 'chessboard' else 'squares'}, "
                f"got {self.cols}×{self.rows}"
            )
        check_ranges(self, {"square_m": Bound(0.0, low_open=True, finite=True, unit="m")})
        if self.kind == "charuco":
            if self.dictionary not in ARUCO_DICTIONARIES:
                raise ConfigError(choices_message("ArUco dictionary", self.dictionary,
                                                  ARUCO_DICTIONARIES))
            if not (0 < self.marker_m < self.square_m):
                raise ConfigError(
                    f"ChArUco marker size must be between 0 and the square size "
                    f"{self.square_m} m, got {self.marker_m!r}")
            needed = (self.cols * self.rows) // 2
            available = self.aruco_dictionary().bytesList.shape[0]
            if needed > available:
                raise ConfigError(f"a {self.cols}×{self.rows} ChArUco board needs {needed} "
                                  f"markers but {self.dictionary} has {available}")

    @classmethod
    def chessboard(cls, cols: int, rows: int, square_m: float) -> Board:
        """A chessboard with ``cols`` × ``rows`` inner corners and squares of ``square_m`` [m]."""
        return cls("chessboard", int(cols), int(rows), float(square_m))

    @classmethod
    def charuco(cls, squares_x: int, squares_y: int, square_m: float, marker_m: float,
                dictionary: str = "DICT_5X5_100") -> Board:
        """A ChArUco board of ``squares_x`` × ``squares_y`` squares; sizes in [m]."""
        return cls("charuco", int(squares_x), int(squares_y), float(square_m),
                   float(marker_m), dictionary)

    @classmethod
    def parse(cls, spec: str) -> Board:
        """Parse a command-line board description.

        "chessboard:9x6:25mm" (inner corners, square) or
        "charuco:7x5:40mm:30mm[:DICT_5X5_100]" (squares, square, marker, dictionary).
        Lengths take a unit: m, cm or mm.
        """
        parts = spec.strip().split(":")
        kind = parts[0].lower()
        if kind not in BOARD_KINDS:
            raise ConfigError(choices_message("board kind", kind, BOARD_KINDS)
                              + " (e.g. chessboard:9x6:25mm or charuco:7x5:40mm:30mm)")
        expected = 3 if kind == "chessboard" else (4, 5)
        if (kind == "chessboard" and len(parts) != 3) or (kind == "charuco"
                                                          and len(parts) not in (4, 5)):
            raise ConfigError(f"board {spec!r} has {len(parts)} ':'-separated fields, "
                              f"expected {expected}: chessboard:9x6:25mm or "
                              "charuco:7x5:40mm:30mm[:DICT_5X5_100]")
        size = re.fullmatch(r"(\d+)[xX×](\d+)", parts[1])
        if size is None:
            raise ConfigError(f"board size {parts[1]!r} must look like 9x6")
        cols, rows = int(size.group(1)), int(size.group(2))
        square = parse_length_m(parts[2])
        if kind == "chessboard":
            return cls.chessboard(cols, rows, square)
        marker = parse_length_m(parts[3])
        dictionary = parts[4].upper() if len(parts) == 5 else "DICT_5X5_100"
        return cls.charuco(cols, rows, square, marker, dictionary)

    @property
    def spec(self) -> str:
        """The :meth:`parse` form of this board, lengths in [mm]."""
        if self.kind == "chessboard":
            return f"chessboard:{self.cols}x{self.rows}:{self.square_m * 1e3:g}mm"
        return (f"charuco:{self.cols}x{self.rows}:{self.square_m * 1e3:g}mm:"
                f"{self.marker_m * 1e3:g}mm:{self.dictionary}")

    @property
    def corner_grid(self) -> tuple[int, int]:
        """Inner corners (along x, along y)."""
        if self.kind == "chessboard":
            return self.cols, self.rows
        return self.cols - 1, self.rows - 1

    @property
    def size_m(self) -> tuple[float, float]:
        """Printed extent of the squares (width, height) in [m]."""
        if self.kind == "chessboard":
            return (self.cols + 1) * self.square_m, (self.rows + 1) * self.square_m
        return self.cols * self.square_m, self.rows * self.square_m

    def object_points(self) -> np.ndarray:
        """The inner corners in the board frame: (N, 3) float64 in [m], z = 0.

        Row-major: corner ``i`` is at column ``i % nx``, row ``i // nx`` with
        ``(nx, ny) = corner_grid``; for ChArUco, ``i`` is OpenCV's ChArUco corner id.
        """
        nx, ny = self.corner_grid
        grid = np.mgrid[0:nx, 0:ny].T.reshape(-1, 2).astype(np.float64)
        return np.column_stack([grid * self.square_m, np.zeros(len(grid))])

    def aruco_dictionary(self) -> cv2.aruco.Dictionary:
        """ChArUco only: the OpenCV dictionary object."""
        if self.kind != "charuco":
            raise InvalidInputError("a chessboard has no ArUco dictionary")
        return cv2.aruco.getPredefinedDictionary(getattr(cv2.aruco, self.dictionary))

    def cv_charuco_board(self) -> cv2.aruco.CharucoBoard:
        """ChArUco only: the equivalent ``cv2.aruco.CharucoBoard`` (for rendering too).

        Its chessboard corners equal :meth:`object_points`, shifted so that corner 0 is the
        origin; ``marker_ids()`` are its marker ids, ``marker_object_points()`` their corners.
        """
        if self.kind != "charuco":
            raise InvalidInputError("a chessboard is not a ChArUco board")
        return cv2.aruco.CharucoBoard((self.cols, self.rows), self.square_m, self.marker_m,
                                      self.aruco_dictionary())

    def marker_ids(self) -> np.ndarray:
        """ChArUco only: (M,) int, ids of the ArUco markers printed on the board."""
        return np.asarray(self.cv_charuco_board().getIds(), dtype=int).ravel()

    def marker_object_points(self) -> np.ndarray:
        """ChArUco only: (M, 4, 3) float64, marker corners in the board frame in [m].

        Corners go clockwise from the marker's top-left as printed (x right, y down on the
        sheet); same frame as :meth:`object_points`.
        """
        board = self.cv_charuco_board()
        pts = np.asarray(board.getObjPoints(), dtype=np.float64).reshape(-1, 4, 3)
        return pts - np.array([self.square_m, self.square_m, 0.0])

    def detect(self, image: np.ndarray, *, max_search_side_px: int = 1280) -> BoardDetection | None:
        """Find the board's corners in an image; ``None`` when the board is not there.

        image: (H, W, 3) uint8 BGR or (H, W) uint8 gray.
        max_search_side_px: chessboards are searched on a copy downscaled to this longest
            side (for speed), then refined to sub-pixel accuracy at full resolution.
        """
        gray = to_gray(image)
        if self.kind == "chessboard":
            found = self._detect_chessboard(gray, max_search_side_px)
        else:
            found = self._detect_charuco(gray)
        if found is None:
            return None
        image_px, ids = found
        return BoardDetection(image_px=image_px, object_m=self.object_points()[ids], ids=ids,
                              sharpness_px=edge_width_px(gray, image_px))

    def _detect_chessboard(self, gray: np.ndarray, max_side: int):
        scale = min(1.0, max_side / max(gray.shape))
        small = gray if scale == 1.0 else cv2.resize(gray, None, fx=scale, fy=scale,
                                                     interpolation=cv2.INTER_AREA)
        flags = cv2.CALIB_CB_ADAPTIVE_THRESH | cv2.CALIB_CB_NORMALIZE_IMAGE
        ok, corners = cv2.findChessboardCorners(small, self.corner_grid,
                                                flags=flags | cv2.CALIB_CB_FAST_CHECK)
        if not ok:
            ok, corners = cv2.findChessboardCornersSB(small, self.corner_grid,
                                                      flags=cv2.CALIB_CB_NORMALIZE_IMAGE)
            if not ok:
                return None
        corners = corners.reshape(-1, 2).astype(np.float64) / scale
        refined = _refine(gray, corners, 0.45)
        return chessboard_order(gray, refined, self.corner_grid), np.arange(len(corners))

    def _detect_charuco(self, gray: np.ndarray):
        detector = cv2.aruco.CharucoDetector(self.cv_charuco_board())
        corners, ids, _, _ = detector.detectBoard(gray)
        if ids is None or len(ids) < 4:
            return None
        ids = np.asarray(ids, dtype=int).ravel()
        corners = np.asarray(corners, dtype=np.float64).reshape(-1, 2)
        if self.cv_charuco_board().checkCharucoCornersCollinear(ids.reshape(-1, 1)):
            return None
        # the window must stay off the markers, inset (square − marker) / 2 in each square
        return _refine(gray, corners, 0.9 * (1 - self.marker_m / self.square_m) / 2), ids


def chessboard_order(gray: np.ndarray, corners_px: np.ndarray,
                     grid: tuple[int, int]) -> np.ndarray:
    """A chessboard's corners (N, 2) [px] in the one order that fixes the board frame.

    OpenCV returns a row-major grid read from either end (a 180° turn of the board frame):
    ``findChessboardCorners`` and ``findChessboardCornersSB`` read the same view from
    opposite ends, and either turns with the view on a board that looks the same turned.
    A board with ``nx + ny`` odd (OpenCV's 9 × 6) is not: its two end squares (each
    between a grid end's first two rows and columns) differ in colour, and the first
    corner is the one at the dark square, as ``findChessboardCorners`` reads it. On a
    board with ``nx + ny`` even the first corner is the end nearer the image's top-left
    (smaller u + v); ``WorkspacePlane.from_board(near=...)`` keeps a known orientation.
    grid: the inner corners (nx, ny).
    """
    nx, ny = grid
    c = np.asarray(corners_px, dtype=np.float64).reshape(ny, nx, 2)
    if (nx + ny) % 2 == 1:
        def shade(square: np.ndarray) -> float:
            centre = square.reshape(-1, 2).mean(axis=0)
            side = max(3, int(0.3 * np.linalg.norm(square[0, 0] - square[1, 1])))
            patch = cv2.getRectSubPix(gray, (side, side), tuple(float(v) for v in centre))
            return float(patch.mean())

        reverse = shade(c[-2:, -2:]) < shade(c[:2, :2])
    else:
        reverse = float(c[-1, -1].sum()) < float(c[0, 0].sum())
    flat = c.reshape(-1, 2)
    return flat[::-1].copy() if reverse else flat


def _refine(gray: np.ndarray, corners: np.ndarray, fraction: float) -> np.ndarray:
    """Sub-pixel corners (N, 2) [px] at full resolution.

    The search window's half-size is ``fraction`` × the smallest corner spacing, 2…15 px:
    as large as the pattern allows without another edge inside it (chessboard: 0.45, no
    neighbouring corner). On the original rig's photos a larger window gave a lower RMS than
    a fixed small one (0.112 px at half-size 11 against 0.124 px at 4).
    """
    d = np.linalg.norm(corners[:, None, :] - corners[None, :, :], axis=2)
    np.fill_diagonal(d, np.inf)
    half = int(np.clip(fraction * d.min(), 2, 15))
    criteria = (cv2.TERM_CRITERIA_EPS + cv2.TERM_CRITERIA_MAX_ITER, 60, 1e-4)
    refined = cv2.cornerSubPix(gray, corners.astype(np.float32).reshape(-1, 1, 2),
                               (half, half), (-1, -1), criteria)
    return refined.reshape(-1, 2).astype(np.float64)


def parse_length_m(text: str) -> float:
    """"25mm" → 0.025, "2.5cm" → 0.025, "0.025m" → 0.025 (a unit is required)."""
    match = re.fullmatch(r"\s*([0-9]*\.?[0-9]+(?:[eE][-+]?\d+)?)\s*(mm|cm|m)\s*", text)
    if match is None:
        raise ConfigError(f"length {text!r} must be a number with a unit: mm, cm or m "
                          "(e.g. 25mm)")
    factor = {"mm": 1e-3, "cm": 1e-2, "m": 1.0}[match.group(2)]
    return float(match.group(1)) * factor


def to_gray(image: np.ndarray) -> np.ndarray:
    """(H, W, 3) BGR or (H, W) uint8 → (H, W) uint8 gray; anything else is an error."""
    image = np.asarray(image)
    if image.dtype != np.uint8 or image.ndim not in (2, 3) or (
            image.ndim == 3 and image.shape[2] not in (1, 3)):
        raise InvalidInputError(
            f"expected an (H, W, 3) BGR or (H, W) gray uint8 image, got shape {image.shape} "
            f"dtype {image.dtype}")
    if image.ndim == 3 and image.shape[2] == 3:
        return cv2.cvtColor(image, cv2.COLOR_BGR2GRAY)
    return image.reshape(image.shape[:2])


def edge_width_px(gray: np.ndarray, corners_px: np.ndarray, half_px: int = 12) -> float:
    """Median width in [px] of the black/white edges around the given corners.

    For a step edge blurred by a Gaussian of sigma s, contrast / steepest gradient equals
    s·√(2π) ≈ 2.5 s, independent of the contrast; a sharp image gives about 1.5–2.5 px.
    corners_px: (N, 2) corner positions in [px].
    """
    g = gray.astype(np.float32)
    gx = cv2.Sobel(g, cv2.CV_32F, 1, 0, ksize=3) / 8.0
    gy = cv2.Sobel(g, cv2.CV_32F, 0, 1, ksize=3) / 8.0
    mag = np.hypot(gx, gy)
    h, w = gray.shape
    widths = []
    for u, v in np.round(corners_px).astype(int):
        u0, u1 = max(u - half_px, 0), min(u + half_px + 1, w)
        v0, v1 = max(v - half_px, 0), min(v + half_px + 1, h)
        patch, grad = g[v0:v1, u0:u1], mag[v0:v1, u0:u1]
        if patch.size < 16:
            continue
        contrast = np.percentile(patch, 95) - np.percentile(patch, 5)
        steepest = np.percentile(grad, 99)
        if contrast > 20 and steepest > 0:
            widths.append(contrast / steepest)
    return float(np.median(widths)) if widths else float("inf")
