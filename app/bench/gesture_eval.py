"""Gestures on labelled real hands: the tracker in tracking mode over each clip (a photo is
a clip of one frame), each frame's hand classified by every classifier, scored with
:mod:`app.gestures.scores` against the labels.

A labelled folder holds the photos and videos and ``labels.csv`` with the header
``file,first_frame,last_frame,label,split``: one row per photo (frames left empty) or per
segment of a video (inclusive frame indices from 0; frames of no row are not scored);
``label`` is ``open``, ``index``, ``fist``, ``pinch`` or ``none``/``other`` (``other:call``
and the like name the pose; all score as NONE); ``split`` is ``train`` or ``held-out``.

Run: ``python -m app.bench.gesture_eval DIR [--split held-out]``.
"""

from __future__ import annotations

import argparse
import csv
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path

import cv2

from app.errors import InvalidInputError
from app.gestures import GestureClassifier, PaperRules
from app.gestures.scores import Scores, score
from app.types import Gesture, Hand

SPLITS = ("train", "held-out")
_WORDS = {"open": Gesture.OPEN, "index": Gesture.INDEX, "fist": Gesture.FIST,
          "pinch": Gesture.PINCH, "none": Gesture.NONE, "other": Gesture.NONE}
_PHOTO_SUFFIXES = (".jpg", ".jpeg", ".png")


@dataclass(frozen=True)
class Clip:
    """One labelled file: ``labels`` maps a frame index to its gesture."""

    path: Path
    labels: dict[int, Gesture]
    split: str


def _label(word: str, where: str) -> Gesture:
    key = word.strip().lower().split(":", 1)[0]
    if key not in _WORDS:
        raise InvalidInputError(f"{where}: label {word!r} is not one of open, index, fist, "
                                "pinch, none, other (or other:NAME)")
    return _WORDS[key]


def read_labels(folder: Path) -> list[Clip]:
    """The clips ``folder/labels.csv`` describes, in file order."""
    table = folder / "labels.csv"
    if not table.is_file():
        raise InvalidInputError(f"no labels.csv in {folder}: write one with the header "
                                "file,first_frame,last_frame,label,split")
    clips: dict[str, dict] = {}
    with table.open(newline="", encoding="utf-8") as f:
        for n, row in enumerate(csv.DictReader(f), start=2):
            where = f"{table}:{n}"
            name, split = (row.get("file") or "").strip(), (row.get("split") or "").strip()
            if not (folder / name).is_file():
                raise InvalidInputError(f"{where}: no file {name!r} beside labels.csv")
            if split not in SPLITS:
                raise InvalidInputError(f"{where}: split {split!r} is not train or held-out")
            gesture = _label(row.get("label") or "", where)
            first, last = (row.get("first_frame") or "").strip(), (row.get("last_frame") or "").strip()
            if not first and not last:
                frames = range(1)
            elif first.isdigit() and last.isdigit() and int(first) <= int(last):
                frames = range(int(first), int(last) + 1)
            else:
                raise InvalidInputError(f"{where}: frames {first!r}..{last!r} must be whole "
                                        "numbers, first ≤ last (or both empty for a photo)")
            clip = clips.setdefault(name, {"labels": {}, "split": split})
            if clip["split"] != split:
                raise InvalidInputError(f"{where}: {name} is in both splits")
            clip["labels"].update({k: gesture for k in frames})
    return [Clip(folder / name, c["labels"], c["split"]) for name, c in clips.items()]


def _frames(path: Path):
    if path.suffix.lower() in _PHOTO_SUFFIXES:
        image = cv2.imread(str(path))
        if image is None:
            raise InvalidInputError(f"{path} is not a readable image")
        yield image
        return
    video = cv2.VideoCapture(str(path))
    try:
        while True:
            ok, image = video.read()
            if not ok:
                return
            yield image
    finally:
        video.release()


def _main_hand(hands: Sequence[Hand]) -> Hand | None:
    return max(hands, key=lambda h: h.presence, default=None)


def run_clips(clips: Sequence[Clip], tracker,
              classifiers: dict[str, Callable[[Hand], Gesture]]) -> dict[str, Scores]:
    """Track each clip from its first frame (``tracker.reset()`` then ``process`` per
    frame) and score every classifier on the labelled frames (NONE without a hand)."""
    pairs: dict[str, list] = {name: [] for name in classifiers}
    for clip in clips:
        tracker.reset()
        labels: list[Gesture] = []
        predicted: dict[str, list[Gesture]] = {name: [] for name in classifiers}
        for k, image in enumerate(_frames(clip.path)):
            hand = _main_hand(tracker.process(image))
            if k not in clip.labels:
                continue
            labels.append(clip.labels[k])
            for name, classify in classifiers.items():
                predicted[name].append(Gesture.NONE if hand is None else classify(hand))
        if len(labels) < len(clip.labels):
            raise InvalidInputError(f"{clip.path} has labels for frames it does not have "
                                    f"({len(labels)} of {len(clip.labels)} labelled frames read)")
        for name in classifiers:
            pairs[name].append((labels, predicted[name]))
    return {name: score(p) for name, p in pairs.items()}


def default_classifiers() -> dict[str, Callable[[Hand], Gesture]]:
    """Today's robust classifier and the paper's rules."""
    return {"robust": GestureClassifier().classify, "paper": PaperRules().classify}


def main(argv: Sequence[str] | None = None) -> int:
    from app.perception import HandTracker

    parser = argparse.ArgumentParser(prog="python -m app.bench.gesture_eval",
                                     description=__doc__.split("\n\n")[0])
    parser.add_argument("folder", type=Path)
    parser.add_argument("--split", choices=(*SPLITS, "all"), default="held-out")
    args = parser.parse_args(argv)
    clips = [c for c in read_labels(args.folder) if args.split in ("all", c.split)]
    results = run_clips(clips, HandTracker("full", device="cpu"), default_classifiers())
    for name, scores in results.items():
        print(f"## {name} ({args.split}, {len(clips)} clips)\n{scores.table()}")
        print("\n".join(f"- misses the bar: {f}" for f in scores.failures()) or "- clears the bar")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
