"""Real photos (HaGRID "call" and "four"): neither is INDEX nor OPEN.

Two sources of keypoints: the official MediaPipe runtime's image keypoints stored in
``mediapipe_reference.json`` (pixels only, no world landmarks), and our own tracker run on
the photos (world landmarks included).
"""

from __future__ import annotations

import collections

import numpy as np
import pytest

from app.gestures import Commander, CommanderConfig, GestureClassifier, PaperRules
from app.types import Gesture

MOVING = (Gesture.INDEX, Gesture.OPEN)


def photo_class(name: str) -> str:
    return name.split("_", 1)[0]


def table(confusion: collections.Counter) -> str:
    """Rows: photo class; columns: gestures."""
    cols = [g.name for g in Gesture]
    lines = ["| class | " + " | ".join(cols) + " |", "|---" * (len(cols) + 1) + "|"]
    for cls in sorted({c for c, _ in confusion}):
        lines.append(f"| {cls} | " + " | ".join(str(confusion[(cls, c)]) for c in cols) + " |")
    return "\n".join(lines)


def test_reference_keypoints_no_call_or_four_is_index_or_open(hands_reference):
    robust, paper = GestureClassifier(), PaperRules()
    conf_robust, conf_paper = collections.Counter(), collections.Counter()
    for name, hands in hands_reference.items():
        for hand in hands:
            px = np.asarray(hand["px"], dtype=np.float64)[:, :2]
            conf_robust[(photo_class(name), robust.classify_points(px).name)] += 1
            conf_paper[(photo_class(name), paper.classify_points(px, hand["score"]).name)] += 1
    print("\nrobust, reference keypoints\n" + table(conf_robust))
    print("paper rules, reference keypoints\n" + table(conf_paper))
    assert sum(conf_robust.values()) >= 15
    assert all(conf_robust[(c, g.name)] == 0 for c in ("call", "four") for g in MOVING)
    wrong_paper = sum(conf_paper[(c, g.name)] for c in ("call", "four") for g in MOVING)
    assert wrong_paper > 0  # the paper's rules do mislabel some: the robust one is better


@pytest.mark.slow
def test_tracker_and_classifier_label_no_call_or_four_as_index_or_open(testdata, hand_tracker):
    import cv2

    tracker = hand_tracker(max_hands=2)
    classifier, paper = GestureClassifier(), PaperRules()
    confusion, conf_paper, sources = (collections.Counter() for _ in range(3))
    for path in sorted((testdata / "hands").glob("*.jpg")):
        hands = tracker.detect(cv2.imread(str(path)))
        for mode in ("discrete", "continuous"):
            # The photo held in front of the camera for a second never arms nor moves.
            commander = Commander(CommanderConfig(mode=mode))
            for i in range(30):
                c = commander.update(hands, i / 30.0)
                assert not (c.armed or c.clutch or c.new_target or c.target_px is not None)
        for hand in hands:
            confusion[(photo_class(path.name), classifier.classify(hand).name)] += 1
            conf_paper[(photo_class(path.name), paper.classify(hand).name)] += 1
            sources[bool(np.all(np.isfinite(hand.world_m)))] += 1
    print("\nrobust, HandTracker.detect on the photos\n" + table(confusion))
    print("paper rules, HandTracker.detect on the photos\n" + table(conf_paper))
    assert sum(confusion.values()) >= 15
    assert sources[True] == sum(confusion.values())  # the tracker's world landmarks were used
    assert all(confusion[(c, g.name)] == 0 for c in ("call", "four") for g in MOVING)
