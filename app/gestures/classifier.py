"""The robust per-frame gesture classifier: joint angles and reach, not raw distances.

Each finger is EXTENDED, CURLED or UNSURE from its summed joint flexion and its reach (see
:mod:`app.gestures.finger_states`); a gesture needs every finger it names to be clearly in
its state, so a half-bent finger gives NONE rather than a guess. Decision order:

- PINCH: thumb and index tips within ``pinch_gap`` palm sizes, the index not curled.
- OPEN: all five fingers extended.
- INDEX: index extended; middle, ring and pinky curled; thumb not extended.
- FIST: the four long fingers curled; thumb not extended.
- NONE: anything else (e.g. "call", "four", "peace", thumbs-up).

The 3-D world landmarks are used when the tracker gives them (fully rotation invariant);
otherwise the 2-D image keypoints (in-plane rotation invariant).
"""

from __future__ import annotations

import enum

import numpy as np

from app.gestures.config import ClassifierConfig
from app.gestures.finger_states import FINGER_NAMES, HandFeatures, hand_features, hand_points
from app.types import Gesture, Hand


class FingerState(enum.Enum):
    """State of one finger."""

    EXTENDED = "extended"
    CURLED = "curled"
    UNSURE = "unsure"


class GestureClassifier:
    """Rotation-, scale- and handedness-invariant gestures from one hand skeleton.

    config: thresholds, see :class:`ClassifierConfig`.
    """

    def __init__(self, config: ClassifierConfig | None = None) -> None:
        self.config = config or ClassifierConfig()

    def finger_states(self, features: HandFeatures) -> dict[str, FingerState]:
        """EXTENDED / CURLED / UNSURE of each finger, thumb first."""
        c = self.config
        curl_deg = np.rad2deg(features.curl_rad)
        states = {}
        for i, name in enumerate(FINGER_NAMES):
            if name == "thumb":
                extended = (curl_deg[0] < c.thumb_extended_curl_deg
                            and features.reach[0] > c.thumb_extended_reach
                            and features.tip_to_pinky_knuckle > c.thumb_out_of_palm)
                states[name] = FingerState.EXTENDED if extended else FingerState.CURLED
                continue
            if curl_deg[i] > c.curled_curl_deg or features.reach[i] < c.curled_reach:
                states[name] = FingerState.CURLED
            elif features.reach[i] > c.straight_reach or (
                    curl_deg[i] < c.extended_curl_deg and features.reach[i] > c.extended_reach):
                states[name] = FingerState.EXTENDED
            else:
                states[name] = FingerState.UNSURE
        return states

    def classify_features(self, features: HandFeatures) -> Gesture:
        """The gesture of one hand's features."""
        s = self.finger_states(features)
        ext = {name: state is FingerState.EXTENDED for name, state in s.items()}
        curled = {name: state is FingerState.CURLED for name, state in s.items()}
        if features.pinch_gap < self.config.pinch_gap and \
                features.reach[1] >= self.config.pinch_min_index_reach:
            return Gesture.PINCH
        if all(ext.values()):
            return Gesture.OPEN
        others = ("middle", "ring", "pinky")
        if ext["index"] and all(curled[n] for n in others) and not ext["thumb"]:
            return Gesture.INDEX
        if all(curled[n] for n in ("index", *others)) and not ext["thumb"]:
            return Gesture.FIST
        return Gesture.NONE

    def classify_points(self, points: np.ndarray, source: str = "image") -> Gesture:
        """The gesture of a (21, 2) [px] or (21, 3) [m] skeleton."""
        return self.classify_features(hand_features(points, source))

    def classify(self, hand: Hand) -> Gesture:
        """The gesture of one tracked hand; NONE below ``min_presence``."""
        if hand.presence < self.config.min_presence:
            return Gesture.NONE
        points, source = hand_points(hand)
        return self.classify_points(points, source)
