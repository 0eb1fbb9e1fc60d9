"""draw_hands: a new image with each finger's bones in that finger's colour."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from app.perception import FINGER_COLORS_BGR, PALM_COLOR_BGR, draw_hands
from app.types import FINGERS, HAND_CONNECTIONS, Hand, Roi

ONE_HAND = "four_0c960166-75b0-4c1b-a3cc-2ddbd5a21703.jpg"


@pytest.fixture(scope="module")
def photo_and_hand(testdata, hand_tracker):
    image = cv2.imread(str(testdata / "hands" / ONE_HAND))
    hands = hand_tracker(max_hands=1).detect(image)
    assert len(hands) == 1
    return image, hands[0]


def distance_to_color(image: np.ndarray, hand: Hand, a: int, b: int, color) -> int:
    """Smallest max-channel difference to ``color`` in the 3×3 pixels around the middle of
    bone a-b (antialiased lines blend at their edges)."""
    u, v = np.round((hand.keypoints_px[a] + hand.keypoints_px[b]) / 2).astype(int)
    window = image[v - 1:v + 2, u - 1:u + 2].reshape(-1, 3).astype(int)
    return int(np.abs(window - np.asarray(color)).max(axis=1).min())


def test_the_input_is_left_untouched_and_a_new_image_returned(photo_and_hand):
    image, hand = photo_and_hand
    before = image.copy()
    overlay = draw_hands(image, [hand])
    assert overlay is not image and not np.shares_memory(overlay, image)
    assert overlay.shape == image.shape and overlay.dtype == np.uint8
    assert np.array_equal(image, before)
    changed = np.any(overlay != image, axis=2)
    # Something was drawn, and only around the hand.
    assert changed.sum() > 500
    vs, us = np.nonzero(changed)
    lo, hi = hand.keypoints_px.min(axis=0) - 15, hand.keypoints_px.max(axis=0) + 15
    assert us.min() >= lo[0] and vs.min() >= lo[1] and us.max() <= hi[0] and vs.max() <= hi[1]


def test_each_finger_is_drawn_in_its_own_colour(photo_and_hand):
    image, hand = photo_and_hand
    overlay = draw_hands(image, [hand])
    for name, joints in FINGERS.items():
        for a, b in zip(joints[1:], joints[2:]):
            assert distance_to_color(overlay, hand, a, b, FINGER_COLORS_BGR[name]) <= 20, name
    assert distance_to_color(overlay, hand, 5, 9, PALM_COLOR_BGR) <= 20
    assert len({tuple(c) for c in FINGER_COLORS_BGR.values()}) == 5


def test_no_hands_gives_an_equal_copy(photo_and_hand):
    image, _ = photo_and_hand
    overlay = draw_hands(image, [])
    assert overlay is not image and np.array_equal(overlay, image)


def test_the_roi_outline_is_drawn_on_request(photo_and_hand):
    image, hand = photo_and_hand
    plain = draw_hands(image, [hand])
    with_roi = draw_hands(image, [hand], draw_roi=True)
    corner = cv2.boxPoints(((*hand.roi.center_px,), (*hand.roi.size_px,),
                            float(np.degrees(hand.roi.rotation_rad))))
    inside = [c for c in np.round(corner).astype(int)
              if 0 <= c[0] < image.shape[1] and 0 <= c[1] < image.shape[0]]
    assert inside, "at least one ROI corner lies in the photo"
    u, v = inside[0]
    assert np.any(with_roi[v - 1:v + 2, u - 1:u + 2] != plain[v - 1:v + 2, u - 1:u + 2])


def test_a_synthetic_hand_draws_every_bone():
    canvas = np.zeros((200, 200, 3), np.uint8)
    angles = np.linspace(0, 2 * np.pi, 21, endpoint=False)
    pts = np.column_stack([100 + 80 * np.cos(angles), 100 + 80 * np.sin(angles)])
    hand = Hand(pts.astype(np.float32), np.zeros(21, np.float32), np.zeros((21, 3), np.float32),
                0.9, 0.9, "Left", Roi(np.array([100.0, 100.0]), np.array([180.0, 180.0]), 0.0))
    overlay = draw_hands(canvas, [hand])
    for a, b in HAND_CONNECTIONS:
        assert overlay[tuple(np.round((pts[a] + pts[b]) / 2).astype(int)[::-1])].any(), (a, b)
