"""Scoring a gesture stream against labels: recall, false positives, lag, the bar."""

from __future__ import annotations

import math

import pytest

from app.errors import InvalidInputError
from app.gestures.scores import score
from app.types import Gesture

N, O, I, F, P = Gesture.NONE, Gesture.OPEN, Gesture.INDEX, Gesture.FIST, Gesture.PINCH


def test_recall_false_positives_and_lag_of_one_clip() -> None:
    labels = [N, N, O, O, O, O, I, I, I, I, N, N]
    guess = [N, I, N, O, O, O, N, N, I, I, N, P]
    s = score([(labels, guess)])
    assert s.per_gesture[O].recall == 0.75                      # 3 of 4 open frames
    assert s.per_gesture[I].recall == 0.5
    assert s.per_gesture[I].false_positives == 1                # frame 1
    assert s.per_gesture[I].false_positive_rate == 1 / 8
    assert s.per_gesture[P].false_positive_rate == 1 / 12
    assert math.isnan(s.per_gesture[F].recall)                  # no fist labelled
    assert s.lags_frames == (1, 2)                              # OPEN one late, INDEX two
    assert s.confusion[(I, N)] == 2


def test_a_gesture_never_seen_lags_its_whole_segment_and_clips_are_apart() -> None:
    s = score([([N, F, F, F], [N, N, N, N]), ([F, F], [F, F])])
    # the second clip starts with a fist: no change to time, so no lag counted there
    assert s.lags_frames == (3,)
    assert s.per_gesture[F].recall == 2 / 5


def test_the_bar_names_what_it_misses() -> None:
    labels = [O] * 10 + [I] * 10 + [F] * 10 + [P] * 10 + [N] * 1000
    perfect = score([(labels, labels)])
    assert perfect.failures() == []
    one_false_index = labels[:-1] + [I]                          # 1 of 1030 non-INDEX frames
    assert perfect.failures() == [] and score([(labels, one_false_index)]).failures() == []
    three = labels[:-3] + [I, I, I]                              # 3 of 1030: over 0.2 %
    assert any("false INDEX" in f for f in score([(labels, three)]).failures())
    unmeasured = score([([N, N], [N, N])]).failures()
    assert len(unmeasured) == 4 and all("recall" in f for f in unmeasured)


def test_one_prediction_per_label() -> None:
    with pytest.raises(InvalidInputError, match="one prediction per labelled frame"):
        score([([N, O], [N])])
