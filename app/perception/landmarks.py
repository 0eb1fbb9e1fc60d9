"""Landmark model outputs → hands in image coordinates.

The model sees a 224×224 crop of a rotated ROI and returns, per crop: 21 landmarks
(x, y in [px] of the crop, z relative depth in the same pixel scale), the hand-presence
probability, the handedness probability and 21 world landmarks in [m] in the crop's
rotated frame. :func:`hand_from_output` maps them back as MediaPipe's
``LandmarkProjectionCalculator`` and ``WorldLandmarkProjectionCalculator`` do.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from app.perception.crop import Crop
from app.types import NUM_KEYPOINTS, Hand, Roi

HANDEDNESS_LABELS = ("Left", "Right")
"""Labels of the model's handedness output, which is the probability of the first one,
"Left" (MediaPipe's ``handedness.txt`` with binary classification). As in MediaPipe, the
label assumes a mirrored (selfie) image: on an unmirrored camera image "Left" is the
person's right hand."""

Z_SCALE = 0.4
"""MediaPipe divides the model's z by this (``normalize_z``) to match its training data."""


@dataclass(frozen=True)
class LandmarkOutputs:
    """The landmark model's outputs for a batch of B crops, in TFLite order.

    landmarks: (B, 63) float32, 21 × (x, y, z) in [px] of the crop.
    presence: (B, 1) float32 hand-presence probability.
    handedness: (B, 1) float32 probability of "Left" (see :data:`HANDEDNESS_LABELS`).
    world: (B, 63) float32, 21 × (x, y, z) in [m].
    """

    landmarks: np.ndarray
    presence: np.ndarray
    handedness: np.ndarray
    world: np.ndarray

    @classmethod
    def from_runner(cls, outputs: list[np.ndarray]) -> LandmarkOutputs:
        """Wrap a runner's output list (Identity, Identity_1, Identity_2, Identity_3)."""
        landmarks, presence, handedness, world = outputs
        batch = landmarks.shape[0]
        return cls(landmarks.reshape(batch, -1), presence.reshape(batch, -1),
                   handedness.reshape(batch, -1), world.reshape(batch, -1))


def hand_from_output(outputs: LandmarkOutputs, index: int, crop: Crop, roi: Roi,
                     image_width_px: int, score: float, track_id: int = -1) -> Hand:
    """The ``index``-th crop's outputs as a :class:`~app.types.Hand` in image coordinates.

    crop: the affine map the crop was cut with; roi: the region it covers.
    image_width_px: width of the input image in [px] (MediaPipe scales z by it).
    score: palm-detection score of the detection that started the track.
    """
    raw = outputs.landmarks[index].reshape(NUM_KEYPOINTS, 3).astype(np.float64)
    keypoints = crop.to_image(raw[:, :2]).astype(np.float32)
    crop_w = crop.size_px[0]
    z = raw[:, 2] * (float(roi.size_px[0]) / crop_w) / image_width_px / Z_SCALE
    z = z.astype(np.float32)
    world = outputs.world[index].reshape(NUM_KEYPOINTS, 3).astype(np.float64)
    c, s = np.cos(roi.rotation_rad), np.sin(roi.rotation_rad)
    world_xy = world[:, :2] @ np.array([[c, -s], [s, c]]).T
    world_m = np.column_stack([world_xy, world[:, 2]]).astype(np.float32)
    p_left = float(outputs.handedness[index, 0])
    is_left = p_left > 0.5
    return Hand(
        keypoints_px=keypoints,
        keypoints_z=z,
        world_m=world_m,
        score=float(score),
        presence=float(outputs.presence[index, 0]),
        handedness=HANDEDNESS_LABELS[0 if is_left else 1],
        roi=roi,
        handedness_score=p_left if is_left else 1.0 - p_left,
        track_id=track_id,
    )
