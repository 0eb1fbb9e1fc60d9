"""What is drawn on the camera image: the hand skeleton, W's outline mapped back onto
the table, the target, the robot's tool projected back onto the table, a ring at the
fingertip that fills over the N frames of a pick, and a small gesture legend.

All positions go back through the calibrated chain (W → H → pixel), so the operator sees
where the robot's workspace lies on their own table.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from app.geometry.mapper import HandMapper
from app.perception import draw_hands
from app.seam.snapshot import StateSnapshot

_BLUE, _RED, _GREEN, _WHITE, _AMBER = (220, 90, 30), (40, 40, 230), (60, 200, 60), \
    (255, 255, 255), (30, 160, 240)
LEGEND = ("open hand: arm", "index, still: pick", "fist: stop", "pinch: gripper")


@dataclass(frozen=True)
class OverlayOptions:
    """Which overlays are drawn."""

    skeleton: bool = True
    workspace: bool = True
    target: bool = True
    tool: bool = True
    ring: bool = True
    legend: bool = True


def _pixels(mapper: HandMapper, xy_w: np.ndarray) -> np.ndarray:
    return np.asarray(mapper.workspace_to_pixel(np.asarray(xy_w, float).reshape(-1, 2)), float)


def workspace_outline_px(mapper: HandMapper, size_m: tuple[float, float],
                         samples: int = 24) -> np.ndarray:
    """W's rectangle mapped back into the image, (4 · samples, 2) [px] around its edge
    (sampled, so lens distortion bends it as it should)."""
    w, h = size_m
    t = np.linspace(0.0, 1.0, samples, endpoint=False)
    edge = np.concatenate([np.stack([t * w, 0 * t], 1), np.stack([w + 0 * t, t * h], 1),
                           np.stack([w - t * w, h + 0 * t], 1), np.stack([0 * t, h - t * h], 1)])
    return _pixels(mapper, edge)


def _point(image: np.ndarray, uv: np.ndarray | None, colour, radius: int, filled: bool) -> None:
    if uv is None or not np.all(np.isfinite(uv)):
        return
    u, v = (int(round(c)) for c in np.ravel(uv)[:2])
    if abs(u) > 10 * image.shape[1] or abs(v) > 10 * image.shape[0]:
        return
    cv2.circle(image, (u, v), radius, colour, -1 if filled else 2, cv2.LINE_AA)


def draw_overlays(snap: StateSnapshot, mapper: HandMapper, size_m: tuple[float, float],
                  options: OverlayOptions) -> np.ndarray | None:
    """The frame of ``snap`` with the chosen overlays, BGR (same size); None without a
    frame."""
    if snap.frame is None:
        return None
    image = snap.frame.image_bgr
    image = draw_hands(image, list(snap.hands)) if options.skeleton and snap.hands \
        else image.copy()
    if options.workspace:
        outline = workspace_outline_px(mapper, size_m)
        if np.all(np.isfinite(outline)):
            cv2.polylines(image, [np.round(outline).astype(np.int32)], True, _BLUE, 2,
                          cv2.LINE_AA)
    if options.target and snap.target_W is not None:
        _point(image, _pixels(mapper, snap.target_W[:2]), _RED, 7, True)
    if options.tool:
        tool_w = mapper.robot_to_workspace(np.asarray(snap.robot.tool_R, float).reshape(1, 3))
        _point(image, _pixels(mapper, tool_w[0, :2]), _GREEN, 8, False)
    tip = snap.fingertip_px
    if tip is not None and np.all(np.isfinite(tip)):
        _point(image, tip, _WHITE, 11, False)
        k, n = snap.gesture.progress
        if options.ring and k > 0:
            centre = tuple(int(round(c)) for c in tip)
            cv2.ellipse(image, centre, (16, 16), -90.0, 0.0, 360.0 * min(k / max(n, 1), 1.0),
                        _AMBER, 4, cv2.LINE_AA)
    if options.legend:
        _legend(image)
    return image


def _legend(image: np.ndarray) -> None:
    scale = max(image.shape[1] / 960.0, 0.4)
    line = int(18 * scale) + 2
    x0, y0 = 8, image.shape[0] - 8 - line * len(LEGEND)
    box = image[max(y0 - 4, 0):image.shape[0] - 4, 4:int(190 * scale) + 12]
    box[:] = (box * 0.45).astype(np.uint8)
    for i, text in enumerate(LEGEND):
        cv2.putText(image, text, (x0, y0 + line * (i + 1) - 4), cv2.FONT_HERSHEY_SIMPLEX,
                    0.5 * scale, _WHITE, 1, cv2.LINE_AA)
