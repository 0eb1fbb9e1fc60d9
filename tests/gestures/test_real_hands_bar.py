"""The issue's bar on labelled real hands (held-out part): recall ≥ 0.90 for OPEN, INDEX,
FIST and PINCH, false INDEX ≤ 0.2 %, false PINCH ≤ 0.5 % of the frames.

The labelled folder (``labels.csv``, see ``app.bench.gesture_eval``) is named by
``HANDSFREE_REAL_HANDS``; without it this test is skipped, saying so (no such folder ships
yet: see ``tests/data/NOTICE``)."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

from app.bench.gesture_eval import default_classifiers, read_labels, run_clips

REAL_HANDS_ENV = "HANDSFREE_REAL_HANDS"


@pytest.mark.slow
def test_robust_classifier_clears_the_bar_on_held_out_real_hands(hand_tracker) -> None:
    folder = os.environ.get(REAL_HANDS_ENV)
    if not folder:
        pytest.skip(f"{REAL_HANDS_ENV} is not set: point it at a folder of labelled real hand "
                    "photos and videos (labels.csv: file,first_frame,last_frame,label,split)")
    clips = [c for c in read_labels(Path(folder)) if c.split == "held-out"]
    assert clips, f"{folder}/labels.csv has no held-out rows"
    results = run_clips(clips, hand_tracker(max_hands=2), default_classifiers())
    for name, scores in results.items():
        print(f"\n{name}\n{scores.table()}")
    assert results["robust"].failures() == []
