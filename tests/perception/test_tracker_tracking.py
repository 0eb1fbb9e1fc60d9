"""HandTracker.process on video-like sequences: the same photo moving a few pixels a frame."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

ONE_HAND = "four_0c960166-75b0-4c1b-a3cc-2ddbd5a21703.jpg"
TWO_HANDS = "call_17d804b5-7118-462d-8191-58d764f591b8.jpg"
SHIFT_PX = np.array([3.0, 2.0])
"""Motion of the photo per frame, (u, v) in [px]."""


def moving(image: np.ndarray, frames: int) -> list[np.ndarray]:
    """The image translated by k · SHIFT_PX in frame k, same size, edges repeated."""
    h, w = image.shape[:2]
    out = []
    for k in range(frames):
        du, dv = k * SHIFT_PX
        M = np.array([[1.0, 0.0, du], [0.0, 1.0, dv]])
        out.append(cv2.warpAffine(image, M, (w, h), borderMode=cv2.BORDER_REPLICATE))
    return out


class LandmarkSpy:
    """Wraps the tracker's landmark runner and records the batch size of every call."""

    def __init__(self, runner):
        self._runner = runner
        self.input_hw = runner.input_hw
        self.batches: list[int] = []

    def __call__(self, batch):
        self.batches.append(batch.shape[0])
        return self._runner(batch)


@pytest.fixture(scope="module")
def one_hand(testdata):
    return cv2.imread(str(testdata / "hands" / ONE_HAND))


@pytest.mark.slow
def test_tracking_reuses_the_roi_and_agrees_with_detect(one_hand, hand_tracker):
    tracker = hand_tracker(max_hands=1)
    frames = moving(one_hand, 8)
    tracked, ran_palm = [], []
    for frame in frames:
        tracked.append(tracker.process(frame))
        ran_palm.append(tracker.last_ran_palm)
        assert ("palm" in tracker.last_timings.ms) == ran_palm[-1]
    assert ran_palm == [True] + [False] * (len(frames) - 1)
    assert all(len(hands) == 1 for hands in tracked)
    assert len({hands[0].track_id for hands in tracked}) == 1
    detector = hand_tracker(max_hands=1)
    for k, (frame, hands) in enumerate(zip(frames, tracked)):
        static = detector.detect(frame)[0]
        err = np.linalg.norm(hands[0].keypoints_px - static.keypoints_px, axis=1)
        assert np.median(err) < 2.0, k
        moved = hands[0].keypoints_px - tracked[0][0].keypoints_px
        assert np.median(np.linalg.norm(moved - k * SHIFT_PX, axis=1)) < 2.0, k
        # The tracking ROI is the one computed from the previous frame's landmarks.
        if k > 0:
            assert np.linalg.norm(hands[0].roi.center_px - tracked[k - 1][0].roi.center_px) < 15


def test_a_lost_hand_is_found_again_by_the_palm_detector(one_hand, hand_tracker):
    tracker = hand_tracker(max_hands=1)
    first = tracker.process(one_hand)
    assert len(first) == 1
    blank = np.full_like(one_hand, 127)
    assert tracker.process(blank) == []
    again = tracker.process(one_hand)
    assert tracker.last_ran_palm
    assert len(again) == 1 and again[0].track_id != first[0].track_id


def test_with_room_for_more_hands_the_palm_detector_keeps_looking(one_hand, hand_tracker):
    tracker = hand_tracker(max_hands=2)
    ids, ran_palm = set(), []
    for frame in moving(one_hand, 7):
        hands = tracker.process(frame)
        ran_palm.append(tracker.last_ran_palm)
        # The palm found again is the tracked hand, not a second one.
        assert len(hands) == 1
        ids.add(hands[0].track_id)
    assert len(ids) == 1
    every = tracker.config.search_every_frames
    assert every == 3
    assert ran_palm == [k % every == 0 for k in range(7)]


def test_a_second_hand_is_found_within_the_search_interval(testdata, hand_tracker):
    tracker = hand_tracker(max_hands=2)
    both = cv2.imread(str(testdata / "hands" / TWO_HANDS))
    one = both.copy()
    one[300:, 250:] = 127  # hides the hand in the lower right
    assert [len(tracker.process(one)) for _ in range(4)] == [1] * 4
    found = [len(tracker.process(both)) for _ in range(tracker.config.search_every_frames)]
    assert found[-1] == 2 and found[:-1] == [1] * (len(found) - 1)
    assert len(tracker.process(both)) == 2 and not tracker.last_ran_palm


@pytest.mark.slow
def test_searching_on_every_frame_as_mediapipe_does(one_hand, model_paths):
    from app.perception import HandTracker, TrackerConfig

    tracker = HandTracker("lite", device="cpu", max_hands=2,
                          config=TrackerConfig(search_every_frames=1))
    for frame in moving(one_hand, 3):
        assert len(tracker.process(frame)) == 1 and tracker.last_ran_palm


def test_two_hands_are_tracked_in_one_landmark_batch(testdata, hand_tracker, monkeypatch):
    tracker = hand_tracker(max_hands=2)
    spy = LandmarkSpy(tracker._landmark)
    monkeypatch.setattr(tracker, "_landmark", spy)
    image = cv2.imread(str(testdata / "hands" / TWO_HANDS))
    ran_palm, ids = [], []
    for frame in moving(image, 5):
        hands = tracker.process(frame)
        ran_palm.append(tracker.last_ran_palm)
        assert len(hands) == 2
        ids.append(tuple(h.track_id for h in hands))
    assert ran_palm == [True, False, False, False, False]
    assert spy.batches == [2] * 5
    assert len(set(ids)) == 1 and len(set(ids[0])) == 2
    assert {h.handedness for h in hands} == {"Left", "Right"}


def test_a_new_frame_size_starts_over(one_hand, hand_tracker):
    tracker = hand_tracker(max_hands=1)
    tracker.process(one_hand)
    tracker.process(one_hand)
    assert not tracker.last_ran_palm
    bigger = cv2.resize(one_hand, None, fx=1.5, fy=1.5, interpolation=cv2.INTER_LINEAR)
    hands = tracker.process(bigger)
    assert tracker.last_ran_palm and len(hands) == 1


def test_the_palm_crop_follows_the_frame_size(one_hand, hand_tracker):
    tracker = hand_tracker(max_hands=1)
    bigger = cv2.resize(one_hand, None, fx=1.5, fy=1.5, interpolation=cv2.INTER_LINEAR)
    first = [tracker.detect(image)[0].keypoints_px for image in (one_hand, bigger)]
    again = [tracker.detect(image)[0].keypoints_px for image in (bigger, one_hand)]
    np.testing.assert_array_equal(again[0], first[1])
    np.testing.assert_array_equal(again[1], first[0])
    np.testing.assert_allclose(first[1], first[0] * 1.5, atol=6.0)


def test_detect_leaves_the_tracking_state_alone(one_hand, hand_tracker):
    tracker = hand_tracker(max_hands=1)
    tracker.process(one_hand)
    assert tracker.detect(np.zeros_like(one_hand)) == []
    tracker.process(one_hand)
    assert not tracker.last_ran_palm


def test_timings_of_the_last_call_cover_every_stage(one_hand, hand_tracker):
    tracker = hand_tracker(max_hands=1)
    tracker.detect(one_hand)
    ms = tracker.last_timings.ms
    assert set(ms) == {"preprocess", "palm", "landmark", "postprocess", "total"}
    assert all(v > 0 for v in ms.values())
    assert ms["total"] == pytest.approx(sum(v for k, v in ms.items() if k != "total"))
