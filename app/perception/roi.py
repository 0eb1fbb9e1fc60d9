"""Regions of interest for the landmark model, from a palm detection or from landmarks.

All in image pixels. Rotation follows MediaPipe: ``rotation_rad`` turns the ROI's "up"
axis from the image's up direction towards the image's +u (right) axis, i.e. clockwise as
seen on screen (v points down); a hand whose fingers point straight up has rotation 0.

- From a palm (``DetectionsToRectsCalculator`` + ``RectTransformationCalculator``): the
  box, turned so that wrist → middle-finger MCP points up, shifted half a box height
  towards the fingers, squared on its long side and scaled 2.6×.
- From landmarks (``HandLandmarksToRectCalculator``): turned so that wrist → the mean of
  the index/middle/ring MCPs points up, the bounding box of the wrist, thumb and finger
  bases in that turned frame, shifted 0.1 of its height towards the fingers, squared and
  scaled 2.0×.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from app.perception.palm import PALM_MIDDLE_MCP, PALM_WRIST, PalmDetection
from app.types import Roi

TRACKING_KEYPOINTS = (0, 1, 2, 3, 5, 6, 9, 10, 13, 14, 17, 18)
"""Landmarks whose extent sets the tracking ROI: wrist, thumb CMC/MCP/IP and the two
lowest joints of each finger (fingertips move too fast to size a box by)."""


@dataclass(frozen=True)
class RoiTransform:
    """How a raw rectangle grows into the landmark model's ROI.

    scale: both sides are multiplied by this after squaring.
    shift_y: centre shift along the ROI's own "down" axis, in units of its height
        (negative: towards the fingers).
    """

    scale: float
    shift_y: float


PALM_ROI = RoiTransform(scale=2.6, shift_y=-0.5)
"""From a palm box to the landmark ROI (``palm_detection_detection_to_roi.pbtxt``)."""

TRACKING_ROI = RoiTransform(scale=2.0, shift_y=-0.1)
"""From landmarks to the next frame's ROI (``hand_landmark_landmarks_to_roi.pbtxt``)."""


def normalize_radians(angle: float) -> float:
    """Wrap an angle in [rad] into [-π, π)."""
    return angle - 2.0 * math.pi * math.floor((angle + math.pi) / (2.0 * math.pi))


def upright_rotation(base_px: np.ndarray, tip_px: np.ndarray) -> float:
    """Rotation in [rad] that makes the direction base → tip point up.

    base_px, tip_px: (2,) (u, v) in [px].
    """
    du, dv = float(tip_px[0] - base_px[0]), float(tip_px[1] - base_px[1])
    return normalize_radians(math.pi / 2.0 - math.atan2(-dv, du))


def transform_rect(center_px: np.ndarray, width_px: float, height_px: float,
                   rotation_rad: float, transform: RoiTransform) -> Roi:
    """Shift, square (long side) and scale a rotated rectangle.

    center_px: (2,) centre in [px]; width_px, height_px: sides in [px];
    rotation_rad: rotation in [rad] (see the module doc).
    """
    c, s = math.cos(rotation_rad), math.sin(rotation_rad)
    shift = height_px * transform.shift_y
    center = np.asarray(center_px, dtype=np.float64) + np.array([-shift * s, shift * c])
    side = max(width_px, height_px) * transform.scale
    return Roi(center, np.array([side, side]), float(rotation_rad))


def roi_from_palm(palm: PalmDetection, transform: RoiTransform = PALM_ROI) -> Roi:
    """The landmark ROI of a palm detection whose box and keypoints are in [px]."""
    box = palm.box
    center = np.array([(box[0] + box[2]) / 2.0, (box[1] + box[3]) / 2.0])
    rotation = upright_rotation(palm.keypoints[PALM_WRIST], palm.keypoints[PALM_MIDDLE_MCP])
    return transform_rect(center, box[2] - box[0], box[3] - box[1], rotation, transform)


def roi_from_landmarks(keypoints_px: np.ndarray,
                       transform: RoiTransform = TRACKING_ROI) -> Roi:
    """The next frame's ROI from a hand's 21 keypoints.

    keypoints_px: (21, 2) (u, v) in [px].
    """
    pts = np.asarray(keypoints_px, dtype=np.float64)
    fingers = ((pts[5] + pts[13]) / 2.0 + pts[9]) / 2.0
    rotation = upright_rotation(pts[0], fingers)
    subset = pts[list(TRACKING_KEYPOINTS)]
    centre_aa = (subset.max(axis=0) + subset.min(axis=0)) / 2.0
    c, s = math.cos(rotation), math.sin(rotation)
    to_roi = np.array([[c, s], [-s, c]])
    local = (subset - centre_aa) @ to_roi.T
    lo, hi = local.min(axis=0), local.max(axis=0)
    centre_local = (lo + hi) / 2.0
    centre = centre_aa + to_roi.T @ centre_local
    width, height = hi - lo
    return transform_rect(centre, float(width), float(height), rotation, transform)


def roi_iou(a: Roi, b: Roi) -> float:
    """IoU of the axis-aligned boxes with the ROIs' centres and sizes (rotation ignored,
    as MediaPipe's association of tracked and detected hands does)."""
    ha, hb = np.asarray(a.size_px) / 2.0, np.asarray(b.size_px) / 2.0
    lo = np.maximum(a.center_px - ha, b.center_px - hb)
    hi = np.minimum(a.center_px + ha, b.center_px + hb)
    inter = float(np.prod(np.clip(hi - lo, 0.0, None)))
    union = float(np.prod(2 * ha) + np.prod(2 * hb)) - inter
    return inter / union if union > 0 else 0.0
