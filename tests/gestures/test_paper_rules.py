"""PaperRules: the paper's finger rule (10 %), index priority and 40 % score, exactly."""

from __future__ import annotations

import numpy as np
import pytest

from app.gestures import PaperRules
from app.types import Gesture

KNUCKLE = {"thumb": 2, "index": 5, "middle": 9, "ring": 13, "pinky": 17}
TIP = {"thumb": 4, "index": 8, "middle": 12, "ring": 16, "pinky": 20}
ANGLE_DEG = {"thumb": 150.0, "index": 105.0, "middle": 90.0, "ring": 75.0, "pinky": 60.0}


def skeleton(tip_distance: dict[str, float]) -> np.ndarray:
    """Wrist at (100, 100) px; every knuckle 50 px from it; each finger a ray, its tip at
    the given distance from the wrist (the joints in between on the ray)."""
    pts = np.zeros((21, 2))
    pts[0] = (100.0, 100.0)
    for name, angle in ANGLE_DEG.items():
        d = np.array([np.cos(np.deg2rad(angle)), -np.sin(np.deg2rad(angle))])
        k, t = KNUCKLE[name], TIP[name]
        first = 1 if name == "thumb" else k
        for i in range(first, t + 1):
            pts[i] = pts[0] + d * 50.0
        pts[t] = pts[0] + d * tip_distance[name]
        pts[t - 1] = pts[0] + d * (50.0 + tip_distance[name]) / 2
    return pts


def ratio_to_distance(ratio: float) -> float:
    """Tip distance D0F for a given (D0F − D0K) / D0F with D0K = 50 px."""
    return 50.0 / (1.0 - ratio)


def test_a_finger_is_closed_below_ten_percent_and_open_at_or_above():
    rules = PaperRules()
    dist = {name: 100.0 for name in TIP}
    dist["ring"] = ratio_to_distance(0.09)
    dist["pinky"] = ratio_to_distance(0.11)
    f = rules.fingers(skeleton(dist))
    assert f.open["ring"] is False
    assert f.open["pinky"] is True
    assert f.open["thumb"] and f.open["index"] and f.open["middle"]


def test_open_needs_all_five_fingers_open():
    rules = PaperRules()
    dist = {name: 100.0 for name in TIP}
    dist["middle"] = 110.0  # the middle finger is the longest: no index priority
    assert rules.classify_points(skeleton(dist)) is Gesture.OPEN
    dist["thumb"] = ratio_to_distance(0.05)
    assert rules.classify_points(skeleton(dist)) is Gesture.NONE


def test_index_with_priority_is_index_even_if_other_fingers_look_open():
    rules = PaperRules()
    dist = {name: 100.0 for name in TIP}
    dist["index"] = 120.0
    assert rules.classify_points(skeleton(dist)) is Gesture.INDEX
    # The thumb tip is not compared: a longer thumb does not take the priority away.
    dist["thumb"] = 200.0
    assert rules.classify_points(skeleton(dist)) is Gesture.INDEX
    # Any of 12, 16, 20 farther than 8 does.
    dist["pinky"] = 121.0
    assert rules.classify_points(skeleton(dist)) is Gesture.OPEN


def test_index_priority_alone_is_not_enough_when_the_index_is_closed():
    dist = {name: 52.0 for name in TIP}  # everything collapsed on the knuckles
    dist["index"] = 54.0  # farthest, but (54 − 50) / 54 = 7 % < 10 %: closed
    assert PaperRules().classify_points(skeleton(dist)) is Gesture.NONE


@pytest.mark.parametrize("score, expected", [(0.39, Gesture.NONE), (0.40, Gesture.INDEX)])
def test_forty_percent_score_threshold_on_presence(score, expected, hand_of):
    from dataclasses import replace

    dist = {name: 60.0 for name in TIP}
    dist["index"] = 120.0
    hand = replace(hand_of(Gesture.INDEX), keypoints_px=skeleton(dist).astype(np.float32),
                   presence=score)
    assert PaperRules().classify(hand) is expected
