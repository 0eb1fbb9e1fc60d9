"""The optional Z axis: the hand's metric depth by PnP, and its bounded change.

The landmark model gives the hand in two forms: image keypoints [px] and metric 3-D world
landmarks [m] around the hand's centre. Both are the same rigid skeleton, so the pose of
the world landmarks in the camera frame C follows from the camera intrinsics K by PnP
(``cv2.solvePnP``); its translation's z is the hand's depth. Depth changes then drive the
robot along the normal of the workspace W, relative to a reference depth, scaled, with a
deadband and a bound.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from app.errors import InvalidInputError
from app.gestures.config import DepthConfig
from app.types import NUM_KEYPOINTS, Hand

MAX_REPROJECTION_PX = 8.0
"""Mean reprojection error in [px] above which a PnP solution is not trusted."""


@dataclass(frozen=True)
class HandPosition:
    """Where the hand is in the camera frame C.

    p_camera_m: (3,) position in [m] of the world-landmark origin (the hand's centre) in C.
    rvec: (3,) rotation in [rad] (axis-angle) of the world landmarks into C.
    reprojection_px: mean reprojection error in [px] of the 21 keypoints.
    """

    p_camera_m: np.ndarray
    rvec: np.ndarray
    reprojection_px: float

    @property
    def depth_m(self) -> float:
        """Distance in [m] of the hand's centre from the camera along its optical axis."""
        return float(self.p_camera_m[2])


def _check_K(K: np.ndarray) -> np.ndarray:
    K = np.asarray(K, dtype=np.float64)
    if K.shape != (3, 3) or not np.all(np.isfinite(K)) or K[0, 0] <= 0 or K[1, 1] <= 0:
        raise InvalidInputError(f"camera matrix K must be a finite (3, 3) with fx, fy > 0, got {K}")
    return K


def hand_position(hand: Hand, K: np.ndarray, dist_coeffs: np.ndarray | None = None,
                  max_reprojection_px: float = MAX_REPROJECTION_PX) -> HandPosition | None:
    """The hand's position in the camera frame from its world and image landmarks.

    K: (3, 3) camera intrinsics in [px]. dist_coeffs: OpenCV distortion coefficients or None.
    Returns None when the hand has no usable world landmarks, PnP fails, or the solution
    reprojects worse than ``max_reprojection_px``, or lies behind the camera.
    """
    K = _check_K(K)
    world = np.asarray(hand.world_m, dtype=np.float64)
    image = np.asarray(hand.keypoints_px, dtype=np.float64)
    if world.shape != (NUM_KEYPOINTS, 3) or image.shape != (NUM_KEYPOINTS, 2):
        raise InvalidInputError("hand needs world_m (21, 3) and keypoints_px (21, 2), got "
                                f"{world.shape} and {image.shape}")
    if not (np.all(np.isfinite(world)) and np.all(np.isfinite(image))):
        return None
    if float(np.ptp(world, axis=0).max()) < 0.01:
        return None
    dist = np.zeros(5) if dist_coeffs is None else np.asarray(dist_coeffs, dtype=np.float64)
    ok, rvec, tvec = cv2.solvePnP(world, image, K, dist, flags=cv2.SOLVEPNP_SQPNP)
    if not ok:
        return None
    ok, rvec, tvec = cv2.solvePnP(world, image, K, dist, rvec, tvec, useExtrinsicGuess=True,
                                  flags=cv2.SOLVEPNP_ITERATIVE)
    if not ok:
        return None
    projected, _ = cv2.projectPoints(world, rvec, tvec, K, dist)
    error = float(np.linalg.norm(projected.reshape(-1, 2) - image, axis=1).mean())
    tvec = tvec.reshape(3)
    if error > max_reprojection_px or tvec[2] <= 0:
        return None
    return HandPosition(p_camera_m=tvec, rvec=rvec.reshape(3), reprojection_px=error)


class DepthAxis:
    """Turns the change of hand depth into a bounded offset along W's normal.

    Moving the hand towards the camera (smaller depth) gives a positive offset: with the
    camera looking down at the table, raising the hand raises the robot.

    config: gain, bound and deadband, see :class:`DepthConfig`.
    """

    def __init__(self, config: DepthConfig | None = None) -> None:
        self.config = config or DepthConfig()
        self.reference_m: float | None = None

    def engage(self, depth_m: float | None) -> None:
        """Take ``depth_m`` in [m] as the zero of the offset (None: no reference)."""
        self.reference_m = None if depth_m is None else float(depth_m)

    def offset_m(self, depth_m: float | None) -> float:
        """Offset in [m] along W's normal for the current depth in [m].

        0 when disabled, without a reference or without a depth; otherwise
        gain × (reference − depth) outside the deadband, clipped to ±max_offset_m.
        """
        c = self.config
        if not c.enabled or self.reference_m is None or depth_m is None:
            return 0.0
        change = self.reference_m - float(depth_m)
        if abs(change) <= c.deadband_m:
            return 0.0
        change -= np.sign(change) * c.deadband_m
        return float(np.clip(c.gain * change, -c.max_offset_m, c.max_offset_m))
