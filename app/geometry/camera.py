"""Camera intrinsics: the pinhole model with OpenCV's 5-term distortion, and its calibration.

Pixel frame: u right, v down, origin at the top-left pixel's centre. Image size is given as
(width, height) in [px], as OpenCV does.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import cv2
import numpy as np

from app.checks import finite_matrix
from app.errors import CalibrationError, InvalidInputError
from app.geometry.board import Board, BoardDetection

IMAGE_SUFFIXES = (".png", ".jpg", ".jpeg", ".bmp", ".tif", ".tiff")

ProgressFn = Callable[[int, int, str], None]
"""progress(done, total, what): called after each step of a long computation."""


@dataclass(frozen=True)
class CameraCalibrationConfig:
    """Settings of :func:`calibrate_camera`.

    max_view_rms_px: views whose reprojection RMS exceeds this in [px] are dropped and the
        fit is redone without them.
    max_edge_width_px: views whose board edges are wider than this in [px] (blur; a sharp
        image gives 1.5–2.5 px, a Gaussian blur of sigma s adds about 2.5 s) are rejected.
    min_views: fewest usable views for a fit.
    min_corners: ChArUco views with fewer detected corners are rejected.
    fix_k3: keep k3 = 0 (the sixth-order radial term is poorly constrained by a few views of
        an ordinary lens and trades off against the focal length).
    coverage_grid: (columns, rows) of the grid on which image coverage is reported.
    """

    max_view_rms_px: float = 1.0
    max_edge_width_px: float = 4.0
    min_views: int = 3
    min_corners: int = 6
    fix_k3: bool = True
    coverage_grid: tuple[int, int] = (4, 3)


@dataclass(frozen=True)
class Coverage:
    """Which cells of a grid laid over the image hold at least one corner of a used view.

    cells: (rows, cols) bool, True where a corner fell.
    """

    cells: np.ndarray

    @property
    def fraction(self) -> float:
        """Share of cells covered, in [0, 1]."""
        return float(self.cells.mean())

    def render(self) -> str:
        """A text map: '#' covered, '.' empty, one line per grid row."""
        return "\n".join("".join("#" if c else "." for c in row) for row in self.cells)

    @classmethod
    def of(cls, points_px: Iterable[np.ndarray], image_size: tuple[int, int],
           grid: tuple[int, int]) -> Coverage:
        """Coverage of the given (N, 2) [px] point sets on a (cols, rows) grid."""
        cols, rows = grid
        cells = np.zeros((rows, cols), dtype=bool)
        w, h = image_size
        for pts in points_px:
            c = np.clip((pts[:, 0] / w * cols).astype(int), 0, cols - 1)
            r = np.clip((pts[:, 1] / h * rows).astype(int), 0, rows - 1)
            cells[r, c] = True
        return cls(cells)


@dataclass(frozen=True)
class RejectedView:
    """A calibration image that was not used, and why (said so a user can act on it)."""

    name: str
    reason: str


@dataclass(frozen=True)
class CameraCalibration:
    """Pinhole intrinsics with distortion, and how well they fit.

    K: (3, 3) float64 camera matrix in [px] (fx, fy, cx, cy).
    dist: (5,) float64 OpenCV distortion (k1, k2, p1, p2, k3), dimensionless.
    image_size: (width, height) in [px] of the images the intrinsics belong to.
    rms: overall reprojection RMS in [px] of the fit (NaN when the intrinsics were given).
    per_view: (M,) reprojection RMS in [px] of each used view, in ``view_names`` order.
    view_names: names (file names or "frame N") of the used views.
    rejected: views left out, with the reason.
    coverage: image cells holding corners of the used views (None when not calibrated here).
    std_intrinsics: (4,) standard deviations of (fx, fy, cx, cy) in [px], NaN if unknown.
    """

    K: np.ndarray
    dist: np.ndarray
    image_size: tuple[int, int]
    rms: float = float("nan")
    per_view: np.ndarray = field(default_factory=lambda: np.zeros(0))
    view_names: tuple[str, ...] = ()
    rejected: tuple[RejectedView, ...] = ()
    coverage: Coverage | None = None
    std_intrinsics: np.ndarray = field(default_factory=lambda: np.full(4, np.nan))

    def __post_init__(self) -> None:
        K = finite_matrix("K", self.K, (3, 3))
        dist = np.asarray(self.dist, dtype=np.float64).ravel()
        if K[0, 0] <= 0 or K[1, 1] <= 0 or not np.allclose(K[2], [0, 0, 1]) or K[1, 0] != 0:
            raise InvalidInputError(f"K must be [[fx, s, cx], [0, fy, cy], [0, 0, 1]] with "
                                    f"fx, fy > 0, got {K.tolist()}")
        if dist.size == 4:
            dist = np.append(dist, 0.0)
        if dist.shape != (5,) or not np.all(np.isfinite(dist)):
            raise InvalidInputError(f"dist must be 5 finite values (k1, k2, p1, p2, k3), got "
                                    f"shape {dist.shape}")
        size = tuple(int(v) for v in self.image_size)
        if len(size) != 2 or min(size) <= 0:
            raise InvalidInputError(f"image_size must be (width, height) > 0 px, got "
                                    f"{self.image_size!r}")
        object.__setattr__(self, "K", K)
        object.__setattr__(self, "dist", dist)
        object.__setattr__(self, "image_size", size)
        object.__setattr__(self, "per_view", np.asarray(self.per_view, dtype=np.float64))

    @property
    def fx(self) -> float:
        """Focal length along u in [px]."""
        return float(self.K[0, 0])

    @property
    def fy(self) -> float:
        """Focal length along v in [px]."""
        return float(self.K[1, 1])

    @property
    def cx(self) -> float:
        """Principal point u in [px]."""
        return float(self.K[0, 2])

    @property
    def cy(self) -> float:
        """Principal point v in [px]."""
        return float(self.K[1, 2])

    def undistort_normalized(self, uv_px: np.ndarray) -> np.ndarray:
        """Pixels (N, 2) [px] → ideal normalised image coordinates (N, 2), z = 1 rays.

        Iterates the inverse distortion to convergence (1e-9 px), not OpenCV's fixed
        five steps.
        """
        uv = np.asarray(uv_px, dtype=np.float64).reshape(-1, 1, 2)
        if uv.shape[0] == 0:
            return np.zeros((0, 2))
        criteria = (cv2.TERM_CRITERIA_COUNT + cv2.TERM_CRITERIA_EPS, 200, 1e-9)
        return cv2.undistortPoints(uv, self.K, self.dist, criteria=criteria).reshape(-1, 2)

    def project(self, points_c: np.ndarray) -> np.ndarray:
        """Points (N, 3) in the camera frame C [m] → pixels (N, 2) [px], with distortion."""
        pts = np.asarray(points_c, dtype=np.float64).reshape(-1, 3)
        if len(pts) == 0:
            return np.zeros((0, 2))
        uv, _ = cv2.projectPoints(pts, np.zeros(3), np.zeros(3), self.K, self.dist)
        return uv.reshape(-1, 2)

    def summary(self) -> str:
        """Quality figures as a few lines of text."""
        lines = [
            f"image size  {self.image_size[0]}×{self.image_size[1]} px",
            f"fx, fy      {self.fx:.2f}, {self.fy:.2f} px"
            + (f"  (±{self.std_intrinsics[0]:.2f}, ±{self.std_intrinsics[1]:.2f})"
               if np.all(np.isfinite(self.std_intrinsics[:2])) else ""),
            f"cx, cy      {self.cx:.2f}, {self.cy:.2f} px"
            + (f"  (±{self.std_intrinsics[2]:.2f}, ±{self.std_intrinsics[3]:.2f})"
               if np.all(np.isfinite(self.std_intrinsics[2:])) else ""),
            "dist        " + ", ".join(f"{d:+.5f}" for d in self.dist),
            f"RMS         {self.rms:.3f} px over {len(self.view_names)} views",
        ]
        for name, err in zip(self.view_names, self.per_view):
            lines.append(f"  {name:<24} {err:.3f} px")
        for rej in self.rejected:
            lines.append(f"  {rej.name:<24} rejected: {rej.reason}")
        if self.coverage is not None:
            lines.append(f"coverage    {self.coverage.fraction * 100:.0f} % of "
                         f"{self.coverage.cells.shape[1]}×{self.coverage.cells.shape[0]} cells")
            lines += ["  " + row for row in self.coverage.render().splitlines()]
        return "\n".join(lines)


def load_images(folder: str | Path) -> list[tuple[str, np.ndarray]]:
    """All images of a folder, sorted by name: [(file name, (H, W, 3) uint8 BGR)]."""
    folder = Path(folder)
    if not folder.is_dir():
        raise InvalidInputError(f"image folder {folder} does not exist")
    files = sorted(p for p in folder.iterdir() if p.suffix.lower() in IMAGE_SUFFIXES)
    if not files:
        raise CalibrationError(f"no images ({', '.join(IMAGE_SUFFIXES)}) in {folder}")
    return [(path.name, read_image(path)) for path in files]


def read_image(path: str | Path) -> np.ndarray:
    """One image file as (H, W, 3) uint8 BGR; InvalidInputError when it cannot be read."""
    image = cv2.imread(str(path), cv2.IMREAD_COLOR)
    if image is None:
        raise InvalidInputError(f"{path} is not a readable image")
    return image


def calibrate_camera(images_bgr: Sequence[np.ndarray] | Sequence[tuple[str, np.ndarray]],
                     board: Board, *, config: CameraCalibrationConfig | None = None,
                     progress: ProgressFn | None = None) -> CameraCalibration:
    """Calibrate intrinsics from views of ``board``.

    images_bgr: (H, W, 3) uint8 BGR images, all the same size, or (name, image) pairs
        (as :func:`load_images` returns) so that rejections name the file.
    Views where the board is missing, blurred or too partial are rejected with the reason;
    then, while the worst view's reprojection RMS exceeds ``config.max_view_rms_px``, it is
    dropped and the fit is redone. Raises :class:`CalibrationError` with fewer than
    ``config.min_views`` usable views.
    """
    config = config or CameraCalibrationConfig()
    named = [item if isinstance(item, tuple) else (f"frame {i}", item)
             for i, item in enumerate(images_bgr)]
    if not named:
        raise CalibrationError("no images given")
    image_size: tuple[int, int] | None = None
    detections: list[tuple[str, BoardDetection]] = []
    rejected: list[RejectedView] = []
    for i, (name, image) in enumerate(named):
        size = (int(image.shape[1]), int(image.shape[0]))
        if image_size is None:
            image_size = size
        if size != image_size:
            rejected.append(RejectedView(name, f"size {size[0]}×{size[1]} px differs from the "
                                         f"first image's {image_size[0]}×{image_size[1]} px"))
        else:
            det = board.detect(image)
            if det is None:
                rejected.append(RejectedView(name, f"no {board.kind} {board.spec} found"))
            elif len(det.ids) < config.min_corners:
                rejected.append(RejectedView(name, f"only {len(det.ids)} corners found, need "
                                             f"{config.min_corners}"))
            elif det.sharpness_px > config.max_edge_width_px:
                rejected.append(RejectedView(
                    name, f"blurry: edges {det.sharpness_px:.1f} px wide > "
                    f"{config.max_edge_width_px:.1f} px"))
            else:
                detections.append((name, det))
        if progress is not None:
            progress(i + 1, len(named), f"corners {name}")
    assert image_size is not None

    flags = cv2.CALIB_FIX_K3 if config.fix_k3 else 0
    while True:
        if len(detections) < config.min_views:
            reasons = "; ".join(f"{r.name}: {r.reason}" for r in rejected) or "none rejected"
            raise CalibrationError(f"only {len(detections)} usable views, need "
                                   f"{config.min_views} ({reasons})")
        rms, K, dist, std, per_view = _fit(detections, image_size, flags)
        worst = int(np.argmax(per_view))
        if per_view[worst] <= config.max_view_rms_px:
            break
        # one view at a time: a bad view raises the others' errors too
        name, _ = detections.pop(worst)
        rejected.append(RejectedView(name, f"reprojection RMS {per_view[worst]:.2f} px > "
                                     f"{config.max_view_rms_px:.2f} px"))
    coverage = Coverage.of([d.image_px for _, d in detections], image_size, config.coverage_grid)
    return CameraCalibration(K=K, dist=dist.ravel()[:5], image_size=image_size, rms=rms,
                             per_view=per_view, view_names=tuple(n for n, _ in detections),
                             rejected=tuple(rejected), coverage=coverage,
                             std_intrinsics=std[:4])


def _fit(detections: list[tuple[str, BoardDetection]], image_size: tuple[int, int], flags: int):
    obj = [d.object_m.astype(np.float32) for _, d in detections]
    img = [d.image_px.astype(np.float32).reshape(-1, 1, 2) for _, d in detections]
    try:
        # cv2's stubs type cameraMatrix/distCoeffs as required; None asks OpenCV for new ones.
        rms, K, dist, _, _, std_in, _, per_view = cv2.calibrateCameraExtended(  # type: ignore[call-overload]
            obj, img, image_size, None, None, flags=flags)
    except cv2.error as exc:
        raise CalibrationError(f"OpenCV could not calibrate from {len(obj)} views: {exc}") from exc
    return (float(rms), K, np.asarray(dist, dtype=np.float64).ravel(),
            np.asarray(std_in, dtype=np.float64).ravel(), np.asarray(per_view).ravel())
