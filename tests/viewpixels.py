"""Where things are drawn on a served page's 3-D view, from the page's own camera (as its
browser reports it to the server) and from screenshots: projection of points in R to page
pixels, the canvas' and the control panel's boxes, colour masks by hue (lighting and
software WebGL change brightness, not hue)."""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np
import viser

_PANEL_BOX = """() => {
  const estop = [...document.querySelectorAll('button')].find(
      b => b.textContent.includes('E-STOP'));
  for (let e = estop; e; e = e.parentElement) {
    const style = getComputedStyle(e), r = e.getBoundingClientRect();
    if ((style.position === 'fixed' || style.position === 'absolute') && r.width > 200)
      return [r.x, r.y, r.width, r.height];
  }
  return null;
}"""
_CANVAS_BOX = """() => {
  const boxes = [...document.querySelectorAll('canvas')].map(c => c.getBoundingClientRect())
      .filter(r => r.width > 0 && r.height > 0).sort((a, b) => b.width * b.height -
                                                      a.width * a.height);
  return boxes.length ? [boxes[0].x, boxes[0].y, boxes[0].width, boxes[0].height] : null;
}"""


@dataclass(frozen=True)
class Box:
    """A page rectangle [CSS px]."""

    x: float
    y: float
    w: float
    h: float

    def contains(self, uv: np.ndarray, margin_px: float = 0.0) -> bool:
        u, v = uv
        return (self.x + margin_px <= u <= self.x + self.w - margin_px
                and self.y + margin_px <= v <= self.y + self.h - margin_px)


def canvas_box(page) -> Box:
    """The 3-D view's canvas on the page."""
    return Box(*page.evaluate(_CANVAS_BOX))


def panel_box(page) -> Box:
    """The control panel (desktop: the floating panel; phone: the bottom sheet)."""
    return Box(*page.evaluate(_PANEL_BOX))


def project(camera: viser.CameraHandle, canvas: Box, p_R: np.ndarray) -> np.ndarray:
    """(n, 2) page pixels [CSS px] of points ``p_R`` (n, 3) [m] through the page's camera
    (viser reports it OpenCV-style: x right, y down, z forward) onto its canvas box."""
    R = viser.transforms.SO3(np.asarray(camera.wxyz)).as_matrix()
    p_c = (np.atleast_2d(np.asarray(p_R, float)) - np.asarray(camera.position)) @ R
    assert np.all(p_c[:, 2] > 0), "a point behind the camera"
    f_px = camera.image_height / 2 / np.tan(camera.fov / 2)
    uv = p_c[:, :2] / p_c[:, 2:] * f_px + (camera.image_width / 2, camera.image_height / 2)
    scale = np.array([canvas.w / camera.image_width, canvas.h / camera.image_height])
    return uv * scale + (canvas.x, canvas.y)


def screenshot(page) -> np.ndarray:
    """(H, W, 3) uint8 RGB of the page (CSS px at device scale 1)."""
    bgr = cv2.imdecode(np.frombuffer(page.screenshot(), np.uint8), cv2.IMREAD_COLOR)
    return bgr[:, :, ::-1].copy()


def hue_mask(rgb: np.ndarray, hue_deg: float, tol_deg: float = 18.0, min_sat: float = 0.45,
             min_val: float = 0.12) -> np.ndarray:
    """(H, W) bool: pixels of hue ``hue_deg`` ± ``tol_deg`` [deg], saturated and not black."""
    hsv = cv2.cvtColor(rgb, cv2.COLOR_RGB2HSV_FULL).astype(np.float32)
    hue = hsv[..., 0] * 360.0 / 256.0
    dist = np.abs((hue - hue_deg + 180.0) % 360.0 - 180.0)
    return (dist <= tol_deg) & (hsv[..., 1] >= 255 * min_sat) & (hsv[..., 2] >= 255 * min_val)


def count_near(mask: np.ndarray, uv: np.ndarray, radius_px: float) -> int:
    """Pixels of ``mask`` within a square of half-side ``radius_px`` around ``uv``."""
    u, v = int(round(uv[0])), int(round(uv[1]))
    r = int(round(radius_px))
    return int(mask[max(v - r, 0):v + r + 1, max(u - r, 0):u + r + 1].sum())


def centroid_near(mask: np.ndarray, uv: np.ndarray, radius_px: float) -> np.ndarray | None:
    """(2,) the centre [px] of ``mask``'s pixels near ``uv`` (as :func:`count_near`), or None."""
    u, v = int(round(uv[0])), int(round(uv[1]))
    r = int(round(radius_px))
    v0, u0 = max(v - r, 0), max(u - r, 0)
    ys, xs = np.nonzero(mask[v0:v + r + 1, u0:u + r + 1])
    return None if xs.size == 0 else np.array([xs.mean() + u0, ys.mean() + v0])
