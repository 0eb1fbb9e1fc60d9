"""The demo's scripted hand: a 21-keypoint skeleton posed by joint angles.

A right hand lies palm down above the table. Each finger is a chain of bones whose
flexion angles pick the pose: all fingers straight (OPEN), only the index straight
(INDEX), or INDEX with the thumb tip on the index tip (PINCH). The skeleton is built in the hand frame (origin at the wrist, +y toward the
fingers, +x toward the little finger, +z out of the back of the hand), in [m].
"""

from __future__ import annotations

import numpy as np

from app.errors import InvalidInputError, choices_message
from app.transform import Transform

_FINGERS = {
    # base (x, y) of the first joint in [m], bone lengths in [m], direction (x, y)
    "thumb": ((-0.022, 0.022), (0.034, 0.030, 0.026), (-0.75, 0.66)),
    "index": ((-0.024, 0.085), (0.040, 0.024, 0.021), (-0.10, 1.0)),
    "middle": ((-0.005, 0.090), (0.045, 0.028, 0.022), (0.0, 1.0)),
    "ring": ((0.014, 0.085), (0.042, 0.026, 0.021), (0.10, 1.0)),
    "pinky": ((0.030, 0.075), (0.033, 0.020, 0.018), (0.22, 1.0)),
}
_ORDER = ("thumb", "index", "middle", "ring", "pinky")
_STRAIGHT = np.radians((4.0, 4.0, 3.0))
_CURLED = np.radians((80.0, 100.0, 60.0))
_THUMB_TUCKED = np.radians((30.0, 60.0, 60.0))
_THUMB_TUCKED_DIR = (0.8, 0.6)


def _chain(base_xy, lengths, direction_xy, flexion_rad) -> np.ndarray:
    """(4, 3) joint positions of one finger: its base and the three joints after it."""
    d0 = np.array([direction_xy[0], direction_xy[1], 0.0])
    d0 /= np.linalg.norm(d0)
    down = np.array([0.0, 0.0, -1.0])
    points = [np.array([base_xy[0], base_xy[1], 0.0])]
    angle = 0.0
    for length, theta in zip(lengths, flexion_rad):
        angle += theta
        points.append(points[-1] + length * (np.cos(angle) * d0 + np.sin(angle) * down))
    return np.array(points)


POSES = ("open", "index", "pinch")
"""The demo hand's poses: all fingers straight, only the index straight, or the INDEX pose
with the thumb tip brought onto the index tip (a PINCH)."""


def hand_skeleton(pose: str) -> np.ndarray:
    """(21, 3) keypoints in [m] in the hand frame for ``pose`` (one of :data:`POSES`).

    The thumb's first point is the CMC joint (keypoint 1); the others start at the MCP
    joints (keypoints 5, 9, 13, 17), MediaPipe's layout.
    """
    if pose not in POSES:
        raise InvalidInputError(choices_message("demo hand pose", pose, POSES))
    if pose == "pinch":
        points = hand_skeleton("index")
        tip = points[8] + np.array([0.006, -0.004, -0.004])
        points[2:5] = points[1] + np.linspace(0.4, 1.0, 3)[:, None] * (tip - points[1])
        return points
    keypoints = [np.zeros(3)]
    for name in _ORDER:
        base, lengths, direction = _FINGERS[name]
        if pose == "open" or name == "index":
            flex = _STRAIGHT
        elif name == "thumb":
            flex, direction = _THUMB_TUCKED, _THUMB_TUCKED_DIR
        else:
            flex = _CURLED
        # thumb: CMC, MCP, IP, tip (keypoints 1-4); others: MCP, PIP, DIP, tip
        keypoints.extend(_chain(base, lengths, direction, flex))
    return np.array(keypoints)


_INDEX_POSE_TIP = hand_skeleton("index")[8]
"""(3,) the index tip of the INDEX pose in the hand frame [m], where ``place_hand`` anchors."""


def place_hand(skeleton_hand: np.ndarray, anchor_table_m: np.ndarray, yaw_rad: float,
               height_m: float) -> np.ndarray:
    """Put a hand-frame skeleton on the table so that its index tip lies over ``anchor``.

    skeleton_hand: (21, 3) in [m], hand frame.
    anchor_table_m: (2,) table position in [m] under the index fingertip of the INDEX pose.
    yaw_rad: rotation of the hand about the table's z axis in [rad] (0: fingers along +y).
    height_m: height of the hand's base plane above the table in [m].
    Returns (21, 3) in [m] in the table frame H.
    """
    c, s = np.cos(yaw_rad), np.sin(yaw_rad)
    R = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    offset = np.array([anchor_table_m[0], anchor_table_m[1], height_m]) - R @ _INDEX_POSE_TIP
    return Transform.from_rotation(R, offset).apply(skeleton_hand)
