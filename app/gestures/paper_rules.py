"""The gesture rules of Nuzzi et al. 2020, Section III, exactly.

1. A finger is considered only if all its keypoints were predicted with a score of at
   least 40 %. MediaPipe gives no per-keypoint score; the closest quantity it has is the
   hand-presence probability of the landmark model, which scores the whole skeleton. We
   apply the 40 % threshold to ``Hand.presence``: below it no finger is considered and the
   gesture is NONE.
2. A finger is closed when (D0F − D0K) / D0F < 10 %, with D0F and D0K the distances of its
   fingertip and of its knuckle from keypoint 0 (the wrist). Knuckles are the paper's 5, 9,
   13, 17; for the thumb, whose knuckle the paper does not name, we use its MCP joint (2).
3. The index is "open with priority" when its fingertip (8) is farther from keypoint 0 than
   the other fingertips 8, 12, 16, 20 (the thumb tip is not compared, as in the paper).

OPEN = all five fingers open; INDEX = the index open with priority. When both hold, INDEX
wins: the priority rule exists to keep the index gesture when other fingers are predicted
open by mistake. Distances are in image pixels, as the paper's OpenPose keypoints were.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from app.gestures.finger_states import FINGER_NAMES, validate_points
from app.types import FINGERS, WRIST, Gesture, Hand

PAPER_SCORE_THRESHOLD = 0.40
PAPER_CLOSED_RATIO = 0.10
_KNUCKLE = {"thumb": 2, "index": 5, "middle": 9, "ring": 13, "pinky": 17}


@dataclass(frozen=True)
class PaperFingers:
    """What the paper's rules see in one hand.

    open: finger name → True when open (False when closed or not considered).
    index_priority: the index fingertip is the farthest from keypoint 0.
    considered: the hand passed the 40 % score threshold.
    """

    open: dict[str, bool]
    index_priority: bool
    considered: bool


class PaperRules:
    """The paper's classifier: OPEN, INDEX or NONE from image keypoints.

    score_threshold: minimum ``Hand.presence`` in [0, 1] (the paper's 40 %).
    closed_ratio: a finger is closed when (D0F − D0K) / D0F is below this (the paper's 10 %).
    """

    def __init__(self, score_threshold: float = PAPER_SCORE_THRESHOLD,
                 closed_ratio: float = PAPER_CLOSED_RATIO) -> None:
        self.score_threshold = float(score_threshold)
        self.closed_ratio = float(closed_ratio)

    def fingers(self, keypoints_px: np.ndarray, score: float = 1.0) -> PaperFingers:
        """Finger states from (21, 2) image keypoints in [px] and a hand score in [0, 1]."""
        pts = validate_points(keypoints_px)
        if score < self.score_threshold:
            return PaperFingers({name: False for name in FINGER_NAMES}, False, False)
        d0 = np.linalg.norm(pts - pts[WRIST], axis=1)
        is_open = {}
        for name in FINGER_NAMES:
            d_tip, d_knuckle = d0[FINGERS[name][-1]], d0[_KNUCKLE[name]]
            is_open[name] = bool(d_tip > 0 and (d_tip - d_knuckle) / d_tip >= self.closed_ratio)
        priority = bool(d0[8] > max(d0[12], d0[16], d0[20]))
        return PaperFingers(is_open, priority, True)

    def classify_points(self, keypoints_px: np.ndarray, score: float = 1.0) -> Gesture:
        """The paper's gesture from (21, 2) image keypoints in [px] and a score in [0, 1]."""
        f = self.fingers(keypoints_px, score)
        if not f.considered:
            return Gesture.NONE
        if f.open["index"] and f.index_priority:
            return Gesture.INDEX
        if all(f.open.values()):
            return Gesture.OPEN
        return Gesture.NONE

    def classify(self, hand: Hand) -> Gesture:
        """The paper's gesture of one tracked hand (image keypoints and presence)."""
        return self.classify_points(hand.keypoints_px, hand.presence)
