"""Inputs a user can get wrong: each gives a clear InvalidInputError, or the honest answer."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from app.errors import ConfigError, InvalidInputError, ModelError
from app.perception import HandTracker, draw_hands

ONE_HAND = "four_0c960166-75b0-4c1b-a3cc-2ddbd5a21703.jpg"

BAD_IMAGES = {
    "none": (None, ["None", "(H, W, 3) uint8 BGR"]),
    "list": ([[0, 0, 0]] * 64, ["list", "numpy array"]),
    "empty": (np.zeros((0, 0, 3), np.uint8), ["empty", "(0, 0, 3)"]),
    "grayscale": (np.zeros((480, 640), np.uint8), ["grayscale", "(480, 640)", "COLOR_GRAY2BGR"]),
    "one channel": (np.zeros((480, 640, 1), np.uint8), ["grayscale", "(480, 640, 1)"]),
    "bgra": (np.zeros((480, 640, 4), np.uint8), ["4 channels", "COLOR_BGRA2BGR"]),
    "two channels": (np.zeros((480, 640, 2), np.uint8), ["2 channels"]),
    "batch": (np.zeros((2, 480, 640, 3), np.uint8), ["4 dimensions", "one frame at a time"]),
    "float": (np.zeros((480, 640, 3), np.float32), ["dtype float32", "uint8"]),
    "uint16": (np.zeros((480, 640, 3), np.uint16), ["dtype uint16"]),
    "nan": (np.full((480, 640, 3), np.nan, np.float32), ["NaN"]),
    "tiny": (np.zeros((20, 640, 3), np.uint8), ["640x20 px", "at least 32 px"]),
    "huge": (np.zeros((40, 20000, 3), np.uint8), ["at most 16384 px"]),
}


@pytest.fixture
def tracker(hand_tracker):
    return hand_tracker(max_hands=2)


@pytest.mark.parametrize("case", BAD_IMAGES, ids=list(BAD_IMAGES))
@pytest.mark.parametrize("call", ["detect", "process", "draw"])
def test_bad_images_are_refused_with_a_message_that_says_why(tracker, case, call):
    image, words = BAD_IMAGES[case]
    run = {"detect": tracker.detect, "process": tracker.process,
           "draw": lambda img: draw_hands(img, [])}[call]
    with pytest.raises(InvalidInputError) as info:
        run(image)
    assert isinstance(info.value, ValueError)
    for word in words:
        assert word in str(info.value)


def test_a_refused_frame_keeps_the_track(hand_tracker, testdata):
    tracker = hand_tracker(max_hands=1)
    image = cv2.imread(str(testdata / "hands" / ONE_HAND))
    tracker.process(image)
    tracker.process(image)
    with pytest.raises(InvalidInputError):
        tracker.process(None)
    assert len(tracker.process(image)) == 1
    assert not tracker.last_ran_palm


@pytest.mark.parametrize("value", [0, 127, 255])
def test_a_blank_image_has_no_hands(tracker, value):
    blank = np.full((480, 640, 3), value, np.uint8)
    assert tracker.detect(blank) == []
    tracker.reset()
    assert tracker.process(blank) == []


def test_smallest_accepted_frame_runs(tracker):
    assert tracker.detect(np.zeros((32, 32, 3), np.uint8)) == []


def test_a_4k_frame_is_processed_like_any_other(tracker, testdata):
    image = cv2.imread(str(testdata / "hands" / ONE_HAND))
    base = tracker.detect(image)
    assert len(base) == 1
    # The photo scaled 4× and placed on a 3840×2160 canvas.
    scale, offset = 4.0, np.array([1100.0, 40.0])
    M = np.array([[scale, 0.0, offset[0]], [0.0, scale, offset[1]]])
    frame = cv2.warpAffine(image, M, (3840, 2160), flags=cv2.INTER_LINEAR)
    hands = tracker.detect(frame)
    assert len(hands) == 1
    expected = base[0].keypoints_px * scale + offset
    hand_size = float(np.ptp(expected, axis=0).max())
    err = np.linalg.norm(hands[0].keypoints_px - expected, axis=1)
    assert np.median(err) < 0.02 * hand_size


def test_views_that_are_not_contiguous_are_accepted(tracker, testdata):
    image = cv2.imread(str(testdata / "hands" / ONE_HAND))
    mirrored = image[:, ::-1]
    hands = tracker.detect(mirrored)
    base = tracker.detect(image)
    assert len(hands) == 1 and len(base) == 1
    # Mirroring the photo swaps the label.
    assert hands[0].handedness != base[0].handedness
    w = image.shape[1]
    u = w - 1 - hands[0].keypoints_px[:, 0]
    assert np.median(np.abs(u - base[0].keypoints_px[:, 0])) < 3.0


@pytest.mark.parametrize("kwargs, error, words", [
    ({"model": "huge"}, ConfigError, ["huge", "full", "lite"]),
    ({"max_hands": 0}, ConfigError, ["max_hands", ">= 1"]),
    ({"max_hands": 1.5}, ConfigError, ["max_hands"]),
    ({"backend": "onnx"}, ModelError, ["onnx", "torch", "litert"]),
    ({"device": "tpu"}, ConfigError, ["tpu", "cpu", "cuda"]),
])
def test_bad_settings_name_the_valid_choices(model_paths, kwargs, error, words):
    with pytest.raises(error) as info:
        HandTracker(**kwargs)
    for word in words:
        assert word in str(info.value)


class CorruptLandmarks:
    """Wraps the landmark runner and spoils its keypoints the way a broken model would."""

    def __init__(self, runner, spoil):
        self._runner, self._spoil = runner, spoil
        self.input_hw = runner.input_hw

    def __call__(self, batch):
        landmarks, presence, handedness, world = self._runner(batch)
        return [self._spoil(landmarks.copy()), presence, handedness, world]


def _nan(landmarks):
    landmarks[:, 5] = np.nan
    return landmarks


def _collapsed(landmarks):
    landmarks[:] = 112.0
    return landmarks


@pytest.mark.parametrize("spoil", [_nan, _collapsed], ids=["nan", "collapsed"])
def test_broken_model_outputs_never_leave_the_tracker(hand_tracker, testdata, monkeypatch, spoil):
    tracker = hand_tracker(max_hands=1)
    image = cv2.imread(str(testdata / "hands" / ONE_HAND))
    monkeypatch.setattr(tracker, "_landmark", CorruptLandmarks(tracker._landmark, spoil))
    if spoil is _nan:
        assert tracker.detect(image) == []
    for _ in range(2):
        assert tracker.process(image) == []
        assert tracker.last_ran_palm


@pytest.mark.parametrize("every", [0, -2, 1.5, True])
def test_a_bad_search_interval_is_refused(every):
    from app.perception import TrackerConfig

    with pytest.raises(ConfigError, match="search_every_frames must be an integer >= 1"):
        TrackerConfig(search_every_frames=every)
