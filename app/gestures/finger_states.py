"""Geometric features of a hand skeleton: joint angles, reach and tip distances.

Every feature is invariant to rotation, scale and mirroring (handedness): angles between
bones, and distances divided by a size of the palm. They are computed from either the
metric world landmarks (3-D, fully invariant to the hand's orientation) or the image
keypoints alone (2-D; invariant to in-plane rotation and scale, degraded by strong
foreshortening).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from app.errors import InvalidInputError
from app.types import FINGERS, NUM_KEYPOINTS, WRIST, Hand

FINGER_NAMES = tuple(FINGERS)
"""("thumb", "index", "middle", "ring", "pinky")."""

_MIN_WORLD_SPREAD_M = 0.01
_EPS = 1e-12
"""Lengths in the points' unit below this count as zero: a bone without a direction (its
joint's flexion is 0), a knuckle or palm of no size."""


def _flexion_joints() -> np.ndarray:
    """The joints whose flexion makes up each finger's curl: (3, 15) keypoint indices of the
    point before, at and after each joint (the bones in and out of it), three per finger,
    thumb first: thumb MCP, IP and a padding joint (the wrist three times: bones of no
    length, flexion 0); then each long finger's MCP (the wrist before it), PIP and DIP."""
    joints: list[tuple[int, ...]] = []
    for name in FINGER_NAMES:
        chain = FINGERS[name] if name == "thumb" else (WRIST, *FINGERS[name])
        joints += [chain[k:k + 3] for k in range(len(chain) - 2)]
        joints += [(WRIST, WRIST, WRIST)] * (3 - (len(chain) - 2))
    return np.array(joints).T


_JOINTS = _flexion_joints()
_KNUCKLES = np.array([FINGERS[n][1] if n == "thumb" else FINGERS[n][0] for n in FINGER_NAMES])
"""The knuckle of each finger that its reach is relative to (thumb: its MCP, keypoint 2)."""
_TIPS = np.array([FINGERS[n][-1] for n in FINGER_NAMES])


def _dots(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Row-wise dot products of two (M, D) arrays, (M,): a stacked matmul, which rounds each
    row as ``np.dot`` of the two vectors does (``einsum`` and ``(a * b).sum`` do not)."""
    return (a[:, None, :] @ b[:, :, None])[:, 0, 0]


def _norms(a: np.ndarray) -> np.ndarray:
    """Row-wise Euclidean norms of an (M, D) array, (M,), rounded as ``np.linalg.norm``."""
    return np.sqrt(_dots(a, a))


def hand_points(hand: Hand) -> tuple[np.ndarray, str]:
    """The keypoints to read gestures from: world landmarks if usable, else the image ones.

    World landmarks are used when all 63 values are finite and the hand spans more than
    1 cm (a tracker that does not produce them passes NaN or zeros).

    Returns: ((21, 3) in [m] and "world") or ((21, 2) in [px] and "image").
    """
    world = np.asarray(hand.world_m, dtype=np.float64)
    if world.shape == (NUM_KEYPOINTS, 3) and np.all(np.isfinite(world)) and \
            float(np.ptp(world, axis=0).max()) > _MIN_WORLD_SPREAD_M:
        return world, "world"
    return validate_points(hand.keypoints_px), "image"


def validate_points(points: np.ndarray) -> np.ndarray:
    """Check a (21, 2) or (21, 3) finite keypoint array and return it as float64."""
    pts = np.asarray(points, dtype=np.float64)
    if pts.ndim != 2 or pts.shape[0] != NUM_KEYPOINTS or pts.shape[1] not in (2, 3):
        raise InvalidInputError(f"keypoints must have shape (21, 2) or (21, 3), got {pts.shape}")
    if not np.all(np.isfinite(pts)):
        raise InvalidInputError("keypoints contain NaN or infinite values")
    return pts


@dataclass(frozen=True)
class HandFeatures:
    """Rotation-, scale- and mirror-invariant features of one hand.

    curl_rad: (5,) sum of the flexion angles of each finger's joints in [rad], thumb first
        (thumb: MCP and IP; long fingers: MCP, PIP and DIP). 0 = straight.
    reach: (5,) fingertip distance from the wrist divided by the knuckle's distance from the
        wrist (thumb: knuckle = MCP, keypoint 2). About 2 for a straight finger, near or below
        1 for a curled one.
    tip_to_index_knuckle: thumb tip (4) distance from the index knuckle (5) in palm sizes.
    tip_to_pinky_knuckle: thumb tip (4) distance from the pinky knuckle (17) in palm sizes.
    pinch_gap: distance between the thumb and index tips (4, 8) in palm sizes.
    palm_size: the length unit above, in the points' unit ([m] or [px]): the larger of the
        wrist-to-middle-knuckle distance and the knuckle line (5 to 17).
    source: "world" or "image", the keypoints the features came from.
    """

    curl_rad: np.ndarray
    reach: np.ndarray
    tip_to_index_knuckle: float
    tip_to_pinky_knuckle: float
    pinch_gap: float
    palm_size: float
    source: str


def hand_features(points: np.ndarray, source: str = "image") -> HandFeatures:
    """Features of a skeleton.

    points: (21, 2) in [px] or (21, 3) in [m] (or any one unit), MediaPipe's order.
    source: label stored in the result ("world" or "image").
    """
    pts = validate_points(points)
    wrist = pts[WRIST]
    before, joint, after = pts[_JOINTS]
    bone_in, bone_out = joint - before, after - joint
    n_in, n_out = _norms(bone_in), _norms(bone_out)
    # A bone shorter than _EPS has no direction: its joint counts as straight (angle 0).
    ok = (n_in >= _EPS) & (n_out >= _EPS)
    cos = _dots(bone_in, bone_out) / np.where(ok, n_in * n_out, 1.0)
    flexion = np.where(ok, np.arccos(np.clip(cos, -1.0, 1.0)), 0.0).reshape(-1, 3)
    reach = _norms(pts[_TIPS] - wrist) / np.maximum(_norms(pts[_KNUCKLES] - wrist), _EPS)
    palm = max(float(np.linalg.norm(pts[9] - wrist)), float(np.linalg.norm(pts[17] - pts[5])),
               _EPS)
    return HandFeatures(
        curl_rad=flexion[:, 0] + flexion[:, 1] + flexion[:, 2],
        reach=reach,
        tip_to_index_knuckle=float(np.linalg.norm(pts[4] - pts[5]) / palm),
        tip_to_pinky_knuckle=float(np.linalg.norm(pts[4] - pts[17]) / palm),
        pinch_gap=float(np.linalg.norm(pts[4] - pts[8]) / palm),
        palm_size=palm,
        source=source,
    )
