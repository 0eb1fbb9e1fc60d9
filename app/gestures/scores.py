"""How well a per-frame gesture stream matches labels: recall and false positives per
gesture, the confusion table, and the lag after each change of the labelled gesture.

Pure bookkeeping over sequences of :class:`app.types.Gesture` (one label and one
prediction per frame, ``Gesture.NONE`` for "no hand" and for every other pose: call,
four, V, thumbs-up); the tracker and the classifier that made the predictions are the
caller's (``app.bench.gesture_eval``).
"""

from __future__ import annotations

import collections
from collections.abc import Sequence
from dataclasses import dataclass

from app.errors import InvalidInputError
from app.types import Gesture

COMMAND_GESTURES = (Gesture.OPEN, Gesture.INDEX, Gesture.FIST, Gesture.PINCH)

ISSUE_BAR = {"recall": {Gesture.OPEN: 0.90, Gesture.INDEX: 0.90, Gesture.FIST: 0.90,
                        Gesture.PINCH: 0.90},
             "false_positive_rate": {Gesture.INDEX: 0.002, Gesture.PINCH: 0.005}}
"""The bar a classifier must clear on real hands: recall per gesture and the largest
false-positive rate of the two gestures that move the robot or its gripper (a false INDEX
picks a target, a false PINCH toggles the gripper)."""


@dataclass(frozen=True)
class GestureScore:
    """One gesture's counts over the frames scored.

    frames: frames labelled with the gesture; hits: of them, predicted as it.
    negatives: frames labelled otherwise; false_positives: of them, predicted as it.
    """

    gesture: Gesture
    frames: int
    hits: int
    negatives: int
    false_positives: int

    @property
    def recall(self) -> float:
        """hits / frames (NaN without a labelled frame)."""
        return self.hits / self.frames if self.frames else float("nan")

    @property
    def false_positive_rate(self) -> float:
        """false_positives / negatives (NaN without a negative frame)."""
        return self.false_positives / self.negatives if self.negatives else float("nan")


@dataclass(frozen=True)
class Scores:
    """Scores of one predictor over labelled sequences.

    per_gesture: a :class:`GestureScore` for each of OPEN, INDEX, FIST, PINCH.
    confusion: (label, prediction) → frames.
    lags_frames: per change of the labelled gesture to a command gesture, frames from
        the change until the prediction first equals the new label (the segment's length
        when it never does).
    """

    per_gesture: dict[Gesture, GestureScore]
    confusion: collections.Counter
    lags_frames: tuple[int, ...]

    def failures(self, bar: dict = ISSUE_BAR) -> list[str]:
        """Where the scores miss ``bar``, in words (empty when they clear it); a gesture
        with no labelled frame fails its recall (it was not measured)."""
        out = []
        for gesture, least in bar["recall"].items():
            s = self.per_gesture[gesture]
            if not s.frames or s.recall < least:
                out.append(f"{gesture.name} recall {s.recall:.3f} over {s.frames} frames "
                           f"(needs ≥ {least})")
        for gesture, most in bar["false_positive_rate"].items():
            s = self.per_gesture[gesture]
            if s.negatives and s.false_positive_rate > most:
                out.append(f"false {gesture.name} {s.false_positive_rate:.4f} of "
                           f"{s.negatives} frames (needs ≤ {most})")
        return out

    def table(self) -> str:
        """Markdown: recall and false-positive rate per gesture, and the lag."""
        rows = ["| gesture | frames | recall | false positives | rate |", "|---|---|---|---|---|"]
        for g, s in self.per_gesture.items():
            rows.append(f"| {g.name} | {s.frames} | {s.recall:.3f} | {s.false_positives} of "
                        f"{s.negatives} | {s.false_positive_rate:.4f} |")
        lags = sorted(self.lags_frames)
        if lags:
            rows.append(f"\nlag after a change: median {lags[len(lags) // 2]} frames, "
                        f"worst {lags[-1]} ({len(lags)} changes)")
        return "\n".join(rows)


def _lags(labels: Sequence[Gesture], predicted: Sequence[Gesture]) -> list[int]:
    lags = []
    start = 0
    for i in range(1, len(labels) + 1):
        if i < len(labels) and labels[i] == labels[start]:
            continue
        if start > 0 and labels[start] in COMMAND_GESTURES:
            segment = range(start, i)
            lags.append(next((k - start for k in segment if predicted[k] == labels[start]),
                             len(segment)))
        start = i
    return lags


def score(sequences: Sequence[tuple[Sequence[Gesture], Sequence[Gesture]]]) -> Scores:
    """Scores over ``sequences`` of (labels, predictions), one pair per clip (a photo is a
    clip of one frame); lags are counted within each clip."""
    confusion: collections.Counter = collections.Counter()
    lags: list[int] = []
    for labels, predicted in sequences:
        if len(labels) != len(predicted):
            raise InvalidInputError(f"{len(labels)} labels but {len(predicted)} predictions "
                                    "in one clip: give one prediction per labelled frame")
        confusion.update(zip(labels, predicted))
        lags += _lags(labels, predicted)
    total = sum(confusion.values())
    per = {}
    for g in COMMAND_GESTURES:
        frames = sum(n for (a, _), n in confusion.items() if a == g)
        predicted_as = sum(n for (_, b), n in confusion.items() if b == g)
        hits = confusion[(g, g)]
        per[g] = GestureScore(g, frames, hits, total - frames, predicted_as - hits)
    return Scores(per, confusion, tuple(lags))
