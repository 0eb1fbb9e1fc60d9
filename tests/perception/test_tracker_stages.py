"""The tracker's geometric stages on constructed inputs: anchors, NMS, ROIs and crops."""

from __future__ import annotations

import math

import numpy as np
import pytest

from app.perception.anchors import ssd_anchors
from app.perception.crop import crop_for_roi, letterbox_roi, to_model_input, warp
from app.perception.palm import PalmDetection, decode_palms, weighted_nms
from app.perception.roi import roi_from_landmarks, roi_from_palm, roi_iou
from app.types import Roi


def test_anchor_grid_matches_the_palm_model_layout():
    anchors = ssd_anchors()
    assert anchors.shape == (2016, 2)
    # 24×24 cells with 2 anchors each, then 12×12 cells with 6 each, row by row.
    assert np.allclose(anchors[0], [0.5 / 24, 0.5 / 24]) and np.allclose(anchors[1], anchors[0])
    assert np.allclose(anchors[2], [1.5 / 24, 0.5 / 24])
    assert np.allclose(anchors[48], [0.5 / 24, 1.5 / 24])
    assert np.allclose(anchors[1152:1158], [0.5 / 12, 0.5 / 12])
    assert np.allclose(anchors[-1], [11.5 / 12, 11.5 / 12])


def test_weighted_nms_merges_overlapping_boxes_by_score():
    boxes = np.array([[0.0, 0.0, 1.0, 1.0], [0.1, 0.0, 1.1, 1.0], [3.0, 3.0, 4.0, 4.0]])
    keypoints = np.zeros((3, 7, 2))
    keypoints[1] += 1.0
    scores = np.array([0.9, 0.6, 0.7])
    out = weighted_nms(boxes, keypoints, scores, iou_threshold=0.3)
    assert [d.score for d in out] == [0.9, 0.7]
    assert out[0].box == pytest.approx([0.04, 0.0, 1.04, 1.0])
    assert out[0].keypoints[0] == pytest.approx([0.4, 0.4])
    assert out[1].box == pytest.approx(boxes[2])


def test_decode_applies_anchors_threshold_and_clipping():
    anchors = ssd_anchors()
    raw = np.zeros((2016, 18), np.float32)
    logits = np.full((2016, 1), -1e9, np.float32)
    raw[100, :4] = [19.2, 0.0, 38.4, 19.2]        # centre +0.1 in x, 0.2 × 0.1 box
    logits[100] = 1e9                              # clipped to 100 before the sigmoid
    logits[200] = 0.1                              # p = 0.525, far away
    out = decode_palms(raw, logits, anchors)
    assert len(out) == 2 and out[0].score == pytest.approx(1.0)
    cx, cy = anchors[100] + [0.1, 0.0]
    assert out[0].box == pytest.approx([cx - 0.1, cy - 0.05, cx + 0.1, cy + 0.05], abs=1e-6)
    assert out[1].score == pytest.approx(1 / (1 + math.exp(-0.1)), abs=1e-6)
    assert decode_palms(raw, np.full((2016, 1), -3.0), anchors) == []


def upright_hand(center=(300.0, 200.0), scale=1.0) -> np.ndarray:
    """A schematic right hand, fingers pointing up (−v), (21, 2) in [px]."""
    pts = np.zeros((21, 2))
    pts[0] = [0, 60]
    pts[1:5] = [[-25, 45], [-40, 25], [-50, 5], [-58, -12]]
    for finger, x in enumerate([-12, 0, 12, 24]):
        base = 5 + 4 * finger
        pts[base:base + 4] = [[x, 0], [x, -25], [x, -42], [x, -55]]
    return pts * scale + np.asarray(center)


def rotate_points(pts: np.ndarray, about: np.ndarray, angle: float) -> np.ndarray:
    c, s = math.cos(angle), math.sin(angle)
    return (pts - about) @ np.array([[c, -s], [s, c]]).T + about


def test_tracking_roi_is_upright_for_an_upright_hand_and_turns_with_it():
    pts = upright_hand()
    roi = roi_from_landmarks(pts)
    assert roi.rotation_rad == pytest.approx(0.0, abs=1e-9)
    # Box of the wrist, the thumb's lower joints and the fingers' two lowest joints (not the
    # tips): u in [-50, 24], v in [-25, 60] → 74 × 85 px; squared on the long side and
    # doubled; shifted 0.1 · 85 px towards the fingers.
    assert roi.size_px == pytest.approx([170.0, 170.0])
    assert roi.center_px == pytest.approx([300.0 - 13.0, 200.0 + 17.5 - 8.5])
    about = np.array([300.0, 200.0])
    turned = roi_from_landmarks(rotate_points(pts, about, math.pi / 2))
    assert turned.rotation_rad == pytest.approx(math.pi / 2)
    assert turned.size_px == pytest.approx(roi.size_px)
    assert turned.center_px == pytest.approx(rotate_points(roi.center_px[None], about,
                                                           math.pi / 2)[0])


def test_palm_roi_is_the_scaled_square_shifted_towards_the_fingers():
    keypoints = np.zeros((7, 2))
    keypoints[0] = [100.0, 150.0]                  # wrist
    keypoints[2] = [160.0, 150.0]                  # middle MCP: fingers point right (+u)
    palm = PalmDetection(np.array([90.0, 120.0, 170.0, 180.0]), keypoints, 0.9)
    roi = roi_from_palm(palm)
    assert roi.rotation_rad == pytest.approx(math.pi / 2)
    assert roi.size_px == pytest.approx([2.6 * 80.0, 2.6 * 80.0])
    # Half the box height (60 px) towards the fingers, which point to +u.
    assert roi.center_px == pytest.approx([130.0 + 30.0, 150.0])


def test_crop_maps_points_back_and_matches_the_warped_pixels():
    image = np.zeros((300, 400, 3), np.uint8)
    image[140:160, 250:270] = 255                   # a white square centred at (259.5, 149.5)
    roi = Roi(np.array([250.0, 150.0]), np.array([100.0, 100.0]), math.radians(30.0))
    crop = crop_for_roi(roi, (224, 224))
    patch = warp(image, crop, replicate_border=True)
    vs, us = np.nonzero(patch[..., 0] > 127)
    centre_crop = np.array([us.mean(), vs.mean()])
    assert crop.to_image(centre_crop[None])[0] == pytest.approx([259.5, 149.5], abs=0.5)
    assert crop.to_image(np.array([[112.0, 112.0]]))[0] == pytest.approx(roi.center_px)


@pytest.mark.parametrize("angle_deg", [0.0, 30.0, -135.0])
def test_the_crop_maps_each_way_are_inverses_for_any_roi(angle_deg):
    roi = Roi(np.array([250.0, 150.0]), np.array([120.0, 80.0]), math.radians(angle_deg))
    crop = crop_for_roi(roi, (224, 192))
    there = np.vstack([crop.M_crop_image, [0.0, 0.0, 1.0]])
    back = np.vstack([crop.M_image_crop, [0.0, 0.0, 1.0]])
    assert np.allclose(there @ back, np.eye(3), atol=1e-12)
    # The ROI's corners land on the crop's corners (pixel centres at integers).
    c, s = math.cos(roi.rotation_rad), math.sin(roi.rotation_rad)
    corner = roi.center_px + np.array([[c, -s], [s, c]]) @ np.array([60.0, 40.0])
    assert crop.to_image(np.array([[224.0, 192.0]]))[0] == pytest.approx(corner)


def test_letterbox_keeps_the_aspect_ratio_with_a_zero_border():
    image = np.full((100, 200, 3), 200, np.uint8)
    crop = crop_for_roi(letterbox_roi(image.shape[:2]), (192, 192))
    patch = warp(image, crop, replicate_border=False)
    assert patch[:40].max() == 0 and patch[-40:].max() == 0
    assert patch[60:130].min() == 200
    corners = crop.to_image(np.array([[0.0, 48.0], [192.0, 144.0]]))
    assert np.allclose(corners, [[0.0, 0.0], [200.0, 100.0]])


def test_model_input_is_rgb_in_unit_range_in_one_contiguous_batch():
    rng = np.random.default_rng(0)
    crops = [rng.integers(0, 256, (224, 224, 3), dtype=np.uint8) for _ in range(2)]
    batch = to_model_input(crops)
    assert batch.shape == (2, 224, 224, 3) and batch.dtype == np.float32
    assert batch.flags.c_contiguous
    expected = np.stack(crops)[..., ::-1].astype(np.float32) * np.float32(1.0 / 255.0)
    assert np.array_equal(batch, expected)


def test_roi_overlap():
    a = Roi(np.array([0.0, 0.0]), np.array([2.0, 2.0]), 0.0)
    b = Roi(np.array([1.0, 0.0]), np.array([2.0, 2.0]), 0.7)
    assert roi_iou(a, a) == pytest.approx(1.0)
    assert roi_iou(a, b) == pytest.approx(2.0 / 6.0)
    assert roi_iou(a, Roi(np.array([5.0, 5.0]), np.array([1.0, 1.0]), 0.0)) == 0.0
