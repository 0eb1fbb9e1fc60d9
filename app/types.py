"""Data passed between the pipeline's stages.

Frames: image (px, u right, v down), camera C, user workspace H, robot workspace W,
robot base R. Every array documents its shape and units.
"""

from __future__ import annotations

import enum
from dataclasses import dataclass, field
from typing import overload

import numpy as np

NUM_KEYPOINTS = 21
"""Keypoints of a hand: 0 wrist; thumb 1-4; index 5-8; middle 9-12; ring 13-16; pinky 17-20."""

WRIST = 0
THUMB = (1, 2, 3, 4)
INDEX = (5, 6, 7, 8)
MIDDLE = (9, 10, 11, 12)
RING = (13, 14, 15, 16)
PINKY = (17, 18, 19, 20)
FINGERS = {"thumb": THUMB, "index": INDEX, "middle": MIDDLE, "ring": RING, "pinky": PINKY}
INDEX_TIP = 8

HAND_CONNECTIONS: tuple[tuple[int, int], ...] = (
    (0, 1), (1, 2), (2, 3), (3, 4),
    (0, 5), (5, 6), (6, 7), (7, 8),
    (5, 9), (9, 10), (10, 11), (11, 12),
    (9, 13), (13, 14), (14, 15), (15, 16),
    (13, 17), (0, 17), (17, 18), (18, 19), (19, 20),
)
"""Skeleton edges (pairs of keypoint indices), MediaPipe's layout."""


@overload
def readonly_copy(a: np.ndarray) -> np.ndarray: ...


@overload
def readonly_copy(a: None) -> None: ...


def readonly_copy(a: np.ndarray | None) -> np.ndarray | None:
    """A read-only float64 copy of ``a`` (None stays None), for immutable snapshots."""
    if a is None:
        return None
    out = np.array(a, dtype=np.float64)
    out.flags.writeable = False
    return out


@dataclass(frozen=True)
class Frame:
    """One image from a source.

    image_bgr: (H, W, 3) uint8, BGR.
    timestamp_s: capture time in [s] on the ``time.monotonic()`` clock.
    index: running frame number of the source, from 0.
    source: short name of the source ("camera:0", "demo", …).
    """

    image_bgr: np.ndarray
    timestamp_s: float
    index: int
    source: str = ""


@dataclass(frozen=True)
class Roi:
    """A rotated square region of the image that holds one hand.

    center_px: (2,) float, centre (u, v) in [px] of the input image.
    size_px: (2,) float, (width, height) in [px].
    rotation_rad: rotation in [rad] as MediaPipe defines it: 0 when the fingers point up
        in the image, positive clockwise as seen on screen (v points down).
    """

    center_px: np.ndarray
    size_px: np.ndarray
    rotation_rad: float


@dataclass(frozen=True)
class Hand:
    """One detected hand.

    keypoints_px: (21, 2) float32, (u, v) in [px] of the input image.
    keypoints_z: (21,) float32, relative depth as MediaPipe defines it (same scale as x
        normalised by the image width; smaller is nearer the camera, wrist ≈ 0).
    world_m: (21, 3) float32, metric 3-D landmarks in [m], origin near the hand's centre.
    score: palm-detection score in [0, 1] of the detection that started this track.
    presence: hand-presence probability in [0, 1] from the landmark model.
    handedness: "Left" or "Right", labelled as the official MediaPipe runtime labels it
        (its label assumes a mirrored, selfie-style image).
    handedness_score: probability in [0, 1] of ``handedness``.
    roi: the region the landmarks were computed in.
    track_id: identity of the hand across frames in tracking mode (``process``); -1 for
        a single-image ``detect`` or a source that does not track.
    """

    keypoints_px: np.ndarray
    keypoints_z: np.ndarray
    world_m: np.ndarray
    score: float
    presence: float
    handedness: str
    roi: Roi
    handedness_score: float = 1.0
    track_id: int = -1


class Gesture(enum.Enum):
    """A recognised hand gesture."""

    NONE = "none"
    OPEN = "open"
    INDEX = "index"
    FIST = "fist"
    PINCH = "pinch"


@dataclass(frozen=True)
class StageTimes:
    """Per-stage latencies of one frame, in [ms]; missing stages are absent."""

    ms: dict[str, float] = field(default_factory=dict)
