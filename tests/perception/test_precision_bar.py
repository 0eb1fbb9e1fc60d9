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


def _bar_failures(ours, theirs, where: str) -> tuple[list[str], list[tuple[float, float]]]:
    """What breaks the bar between two trackers' hands in one frame, and per matched hand
    the (median, p90) keypoint distance in [px]."""
    if len(ours) != len(theirs):
        return [f"{where}: {len(ours)} hands vs {len(theirs)}"], []
    failures, errors = [], []
    for a, b in zip(ours, theirs):
        err = np.linalg.norm(a.keypoints_px - b.keypoints_px, axis=1)
        median, p90 = float(np.median(err)), float(np.percentile(err, 90))
        if median > MEDIAN_PX or p90 > P90_PX:
            failures.append(f"{where}: median {median:.3f} px, p90 {p90:.3f} px")
        if a.handedness != b.handedness:
            failures.append(f"{where}: {a.handedness} vs {b.handedness}")
        errors.append((median, p90))
    return failures, errors


def _assert_same_hands(ours, theirs, where: str) -> list[tuple[float, float]]:
    failures, errors = _bar_failures(ours, theirs, where)
    assert not failures, failures
    return errors


@pytest.fixture(scope="module")
def photos(testdata):
    paths = sorted((testdata / "hands").glob("*.jpg"))
    assert len(paths) >= 15
    return {p.name: _fitted(cv2.imread(str(p))) for p in paths}


@pytest.fixture(scope="module")
def litert_hands(photos, hand_tracker):
    """Per photo, the reference's hands (``detect`` keeps no state between photos, so each
    photo is detected once for every runtime judged against it)."""
    reference = hand_tracker(2, "litert")
    return {name: reference.detect(frame) for name, frame in photos.items()}


@pytest.mark.slow
@pytest.mark.parametrize("backend", CHECKED)
def test_photos_at_640x480_agree_with_litert_within_the_bar(photos, litert_hands,
                                                            hand_tracker, backend):
    ours = hand_tracker(2, backend)
    errors, hands = [], 0
    for name, frame in photos.items():
        theirs = litert_hands[name]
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


@pytest.mark.slow
def test_int8_is_offered_to_auto_only_if_it_passes_the_bar(photos, litert_hands,
                                                           hand_tracker):
    """NNCF's int8 models (``app/perception/int8.py``), calibrated on these very photos
    (which favours them), judged by the same bar: ``auto`` may choose int8 exactly when
    they pass it. (Quantized once per model, runtime, recipe and calibration set; later
    runs judge the very models NNCF made, read back from the IR cache.)"""
    from app.perception import HandTracker
    from app.perception.int8 import Int8Runner, calibration_batches

    floats = hand_tracker(2, "openvino")
    landmark_inputs, palm_inputs = calibration_batches(floats, photos.values())
    int8 = HandTracker("full", device="cpu", max_hands=2, backend="openvino")
    int8._landmark = Int8Runner(floats._landmark, landmark_inputs)
    int8._palm = Int8Runner(floats._palm, palm_inputs)
    failures, errors = [], []
    for name, frame in photos.items():
        broken, measured = _bar_failures(int8.detect(frame), litert_hands[name], name)
        failures += broken
        errors += measured
    passes = not failures
    quantized = "quantized now" if int8._landmark.built or int8._palm.built else "cached"
    print(f"\nint8 ({quantized}) vs litert on {len(photos)} photos at 640x480: "
          f"{len(failures)} breaks of "
          f"the bar; worst per-hand median {max(e[0] for e in errors):.3f} px, p90 "
          f"{max(e[1] for e in errors):.3f} px; e.g. {failures[:3]}")
    offered = "openvino-int8" in CPU_BACKENDS
    assert offered == passes, ("int8 passes the bar: offer it to auto" if passes else
                               f"int8 is offered to auto but breaks the bar: {failures[:5]}")


def test_the_int8_cache_key_names_the_model_and_every_calibration_batch(hand_tracker):
    """A cached int8 model is read back only for the same float model and the very same
    calibration batches: one value changed, one batch fewer, or the other model, and it is
    quantized again."""
    from app.perception.int8 import int8_key

    tracker = hand_tracker(1, "openvino")
    palm = tracker._palm
    batches = [np.random.default_rng(k).random((1, *palm.input_hw, 3), dtype=np.float32)
               for k in range(3)]
    key = int8_key(palm, batches)
    assert int8_key(palm, [b.copy() for b in batches]) == key
    changed = [b.copy() for b in batches]
    changed[2][0, 5, 5, 1] += 0.25
    assert int8_key(palm, changed) != key
    assert int8_key(palm, batches[:2]) != key
    landmark = tracker._landmark
    other = int8_key(landmark, [np.zeros((1, *landmark.input_hw, 3), np.float32)])
    assert other.folder != key.folder and other.model_name != key.model_name
