"""Drawing of hand skeletons on a copy of the frame.

Each finger's bones get their own colour (:data:`FINGER_COLORS_BGR`), the palm's bones
(wrist to the finger bases and across the knuckles) :data:`PALM_COLOR_BGR`; joints are
filled dots in the colour of their finger with a dark rim. Line width and dot size follow
the hand's size in the image, so a small far hand is not buried under its own skeleton.
"""

from __future__ import annotations

from collections.abc import Sequence

import cv2
import numpy as np

from app.images import check_image
from app.types import FINGERS, HAND_CONNECTIONS, WRIST, Hand

FINGER_COLORS_BGR: dict[str, tuple[int, int, int]] = {
    "thumb": (0, 200, 255),
    "index": (60, 220, 60),
    "middle": (255, 160, 0),
    "ring": (255, 60, 200),
    "pinky": (40, 40, 255),
}
"""Colour of each finger's bones and joints, BGR."""

PALM_COLOR_BGR = (235, 235, 235)
"""Colour of the palm's bones and the wrist, BGR."""

RIM_COLOR_BGR = (40, 40, 40)


FINGER_OF: dict[int, str] = {k: name for name, joints in FINGERS.items() for k in joints}
"""Finger name of each keypoint index (the wrist, 0, belongs to none)."""


def edge_color(a: int, b: int) -> tuple[int, int, int]:
    """Colour of the skeleton edge between keypoints ``a`` and ``b``: the finger's when
    both ends belong to it or one end is the wrist and the other the thumb's base, the
    palm's otherwise."""
    fa, fb = FINGER_OF.get(a), FINGER_OF.get(b)
    if fa is not None and fa == fb:
        return FINGER_COLORS_BGR[fa]
    if WRIST in (a, b) and "thumb" in (fa, fb):
        return FINGER_COLORS_BGR["thumb"]
    return PALM_COLOR_BGR


def draw_hands(image_bgr: np.ndarray, hands: Sequence[Hand], draw_roi: bool = False) -> np.ndarray:
    """The frame with each hand's skeleton drawn on it; ``image_bgr`` is left untouched.

    image_bgr: (H, W, 3) uint8 BGR.
    hands: hands found in this image (keypoints in its [px]).
    draw_roi: also outline the rotated region each hand was read from.
    Returns a new (H, W, 3) uint8 BGR image.
    """
    canvas = check_image(image_bgr).copy()
    for hand in hands:
        pts = np.asarray(hand.keypoints_px, dtype=np.float64)
        if pts.shape != (21, 2) or not np.isfinite(pts).all():
            continue
        extent = float(np.ptp(pts, axis=0).max())
        thickness = max(2, int(round(extent / 50.0)))
        radius = thickness + 1
        if draw_roi:
            box = cv2.boxPoints(((float(hand.roi.center_px[0]), float(hand.roi.center_px[1])),
                                 (float(hand.roi.size_px[0]), float(hand.roi.size_px[1])),
                                 float(np.degrees(hand.roi.rotation_rad))))
            cv2.polylines(canvas, [np.round(box).astype(np.int32)], True, PALM_COLOR_BGR, 1,
                          cv2.LINE_AA)
        ipts = np.round(pts).astype(np.int32)
        for a, b in HAND_CONNECTIONS:
            cv2.line(canvas, tuple(ipts[a]), tuple(ipts[b]), edge_color(a, b), thickness,
                     cv2.LINE_AA)
        for k, p in enumerate(ipts):
            color = FINGER_COLORS_BGR[FINGER_OF[k]] if k in FINGER_OF else PALM_COLOR_BGR
            cv2.circle(canvas, tuple(p), radius, RIM_COLOR_BGR, -1, cv2.LINE_AA)
            cv2.circle(canvas, tuple(p), max(1, radius - 1), color, -1, cv2.LINE_AA)
    return canvas
