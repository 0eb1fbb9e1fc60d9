"""Drawing for the calibration wizard: corners, coverage, the table grid, messages.

Pure functions on BGR images (no GUI here), so the steps stay about logic and the drawing
can be checked on its own. Pixel coordinates are (u, v) in [px], u right, v down.
"""

from __future__ import annotations

import cv2
import numpy as np

OK_BGR = (60, 200, 60)
BAD_BGR = (40, 40, 230)
X_BGR = (40, 40, 230)
Y_BGR = (40, 200, 40)
GRID_BGR = (230, 200, 40)


def draw_corners(image: np.ndarray, corners_px: np.ndarray | None, *, found: bool) -> np.ndarray:
    """Mark detected corners (N, 2) [px] in place; a red banner when none were found."""
    if corners_px is None or not found:
        banner(image, "no board in view", BAD_BGR)
        return image
    pts = np.round(np.asarray(corners_px, dtype=float)).astype(np.int32)
    cv2.polylines(image, [pts.reshape(-1, 1, 2)], False, (200, 160, 40), 1, cv2.LINE_AA)
    for p in pts:
        cv2.circle(image, tuple(int(v) for v in p), 3, OK_BGR, -1, cv2.LINE_AA)
    cv2.circle(image, tuple(int(v) for v in pts[0]), 6, X_BGR, 2, cv2.LINE_AA)
    banner(image, f"{len(pts)} corners", OK_BGR)
    return image


def banner(image: np.ndarray, text: str, colour: tuple[int, int, int]) -> None:
    """Write ``text`` at the bottom-left of ``image`` in place, outlined for contrast."""
    h = image.shape[0]
    org = (8, h - 10)
    cv2.putText(image, text, org, cv2.FONT_HERSHEY_SIMPLEX, 0.6, (0, 0, 0), 3, cv2.LINE_AA)
    cv2.putText(image, text, org, cv2.FONT_HERSHEY_SIMPLEX, 0.6, colour, 1, cv2.LINE_AA)


def coverage_image(cells: np.ndarray, size_px: tuple[int, int] = (160, 120)) -> np.ndarray:
    """A small picture of a coverage grid: (rows, cols) bool → (h, w, 3) uint8 BGR.

    Covered cells are green, empty ones dark grey, with the grid drawn over them.
    """
    rows, cols = cells.shape
    w, h = size_px
    small = np.where(cells[..., None], np.array(OK_BGR, np.uint8),
                     np.array((70, 70, 70), np.uint8)).astype(np.uint8)
    image = cv2.resize(small, (w, h), interpolation=cv2.INTER_NEAREST)
    for c in range(1, cols):
        x = int(round(c * w / cols))
        cv2.line(image, (x, 0), (x, h - 1), (20, 20, 20), 1)
    for r in range(1, rows):
        y = int(round(r * h / rows))
        cv2.line(image, (0, y), (w - 1, y), (20, 20, 20), 1)
    return image


def points_coverage_overlay(image: np.ndarray, views_px: list[np.ndarray]) -> np.ndarray:
    """Dots in place at every corner of the views captured so far (faint), (N, 2) [px] each."""
    for pts in views_px:
        for p in np.round(pts).astype(np.int32):
            cv2.circle(image, (int(p[0]), int(p[1])), 1, (200, 200, 200), -1)
    return image


def _polyline(image: np.ndarray, uv: np.ndarray, colour, thickness: int) -> None:
    good = np.all(np.isfinite(uv), axis=1)
    if good.sum() < 2:
        return
    h, w = image.shape[:2]
    pts = np.clip(uv[good], -10 * max(h, w), 10 * max(h, w))
    cv2.polylines(image, [np.round(pts).astype(np.int32).reshape(-1, 1, 2)], False, colour,
                  thickness, cv2.LINE_AA)


def draw_plane_grid(image: np.ndarray, plane_to_pixel, extent_m: tuple[float, float, float, float],
                    step_m: float, axis_m: float) -> np.ndarray:
    """Draw in place a metric grid, the origin and the x/y axes of a table plane.

    plane_to_pixel: maps (N, 2) points on the plane [m] to (N, 2) pixels [px].
    extent_m: (x_min, y_min, x_max, y_max) of the grid on the plane in [m].
    step_m: grid spacing in [m]. axis_m: length of the drawn axes in [m].
    """
    x0, y0, x1, y1 = extent_m
    xs = np.arange(np.ceil(x0 / step_m), np.floor(x1 / step_m) + 1) * step_m
    ys = np.arange(np.ceil(y0 / step_m), np.floor(y1 / step_m) + 1) * step_m
    t = np.linspace(0.0, 1.0, 24)
    for x in xs:
        _polyline(image, plane_to_pixel(np.column_stack([np.full_like(t, x), y0 + t * (y1 - y0)])),
                  GRID_BGR, 1)
    for y in ys:
        _polyline(image, plane_to_pixel(np.column_stack([x0 + t * (x1 - x0), np.full_like(t, y)])),
                  GRID_BGR, 1)
    a = np.linspace(0.0, axis_m, 12)
    _polyline(image, plane_to_pixel(np.column_stack([a, np.zeros_like(a)])), X_BGR, 3)
    _polyline(image, plane_to_pixel(np.column_stack([np.zeros_like(a), a])), Y_BGR, 3)
    origin = plane_to_pixel(np.zeros((1, 2)))[0]
    if np.all(np.isfinite(origin)):
        cv2.circle(image, (int(round(origin[0])), int(round(origin[1]))), 6, (255, 255, 255), 2,
                   cv2.LINE_AA)
    return image
