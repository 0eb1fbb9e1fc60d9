"""The accuracy bar every runtime and precision that ``auto`` may choose must pass.

Against the float reference, LiteRT (the official interpreter) running the same pipeline,
at 640×480: per hand, the median keypoint distance ≤ 0.5 px and the 90th percentile
≤ 1.5 px; the same hands found (presence unchanged) with the same handedness. On the test
photos fitted into a 640×480 frame (``detect``), and on a drifting 640×480 video of them
tracked frame to frame (``process``). LiteRT itself is held to the official MediaPipe
runtime's output in ``test_tracker_reference.py``.
"""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from app.bench.perception import video_frames
from app.perception.backend_choice import CPU_BACKENDS

MEDIAN_PX = 0.5
P90_PX = 1.5

CHECKED = ("openvino", "torch")
"""The runtimes held to the bar here; LiteRT is the reference."""


def test_every_runtime_auto_may_choose_is_held_to_the_bar():
    assert set(CPU_BACKENDS) == set(CHECKED) | {"litert"}


def _fitted(image: np.ndarray) -> np.ndarray:
    return video_frames(image, 1)[0]


def _assert_same_hands(ours, theirs, where: str) -> list[tuple[float, float]]:
    assert len(ours) == len(theirs), f"{where}: {len(ours)} hands vs {len(theirs)}"
    errors = []
    for a, b in zip(ours, theirs):
        err = np.linalg.norm(a.keypoints_px - b.keypoints_px, axis=1)
        median, p90 = float(np.median(err)), float(np.percentile(err, 90))
        assert median <= MEDIAN_PX and p90 <= P90_PX, f"{where}: {median:.3f} / {p90:.3f} px"
        assert a.handedness == b.handedness, where
        errors.append((median, p90))
    return errors


@pytest.fixture(scope="module")
def photos(testdata):
    paths = sorted((testdata / "hands").glob("*.jpg"))
    assert len(paths) >= 15
    return {p.name: _fitted(cv2.imread(str(p))) for p in paths}


@pytest.mark.slow
@pytest.mark.parametrize("backend", CHECKED)
def test_photos_at_640x480_agree_with_litert_within_the_bar(photos, hand_tracker, backend):
    ours, reference = hand_tracker(2, backend), hand_tracker(2, "litert")
    errors, hands = [], 0
    for name, frame in photos.items():
        theirs = reference.detect(frame)
        errors += _assert_same_hands(ours.detect(frame), theirs, name)
        hands += len(theirs)
    assert hands >= 15
    print(f"\n{backend} vs litert on {len(photos)} photos at 640x480, {hands} hands: worst "
          f"per-hand median {max(e[0] for e in errors):.3f} px, p90 "
          f"{max(e[1] for e in errors):.3f} px")


@pytest.mark.slow
@pytest.mark.parametrize("backend", CHECKED)
def test_tracking_a_video_agrees_with_litert_frame_by_frame(photos, hand_tracker, backend):
    ours, reference = hand_tracker(1, backend), hand_tracker(1, "litert")
    first = next(iter(photos.values()))
    frames = video_frames(cv2.resize(first, (640, 480)), 60)
    for k, frame in enumerate(frames):
        theirs = reference.process(frame)
        assert theirs, f"frame {k}: LiteRT lost the hand"
        _assert_same_hands(ours.process(frame), theirs, f"frame {k}")
