"""HandTracker.detect against what the official MediaPipe runtime found in the same photos.

``mediapipe_reference.json`` was written by MediaPipe 0.10.21 (``mp.solutions.hands``,
static images, model complexity 1, 2 hands, min confidence 0.5). A tracked hand matches a
reference hand when their wrists are within 10 % of the reference hand's size (the longer
side of its keypoints' bounding box).
"""

from __future__ import annotations

import cv2
import numpy as np
import pytest


@pytest.fixture(scope="module")
def comparison(testdata, hands_reference, hand_tracker):
    tracker = hand_tracker(max_hands=2)
    rows, missed, extra = [], [], 0
    for name, ref_hands in sorted(hands_reference.items()):
        image = cv2.imread(str(testdata / "hands" / name))
        assert image is not None, name
        found = tracker.detect(image)
        used: set[int] = set()
        for ref in ref_hands:
            px = np.asarray(ref["px"], dtype=np.float64)
            size = float(np.ptp(px[:, :2], axis=0).max())
            dist = [np.linalg.norm(h.keypoints_px[0] - px[0, :2]) for h in found]
            candidates = [j for j, d in enumerate(dist) if d < 0.1 * size and j not in used]
            if not candidates:
                missed.append(name)
                continue
            j = min(candidates, key=lambda k: dist[k])
            used.add(j)
            hand = found[j]
            err = np.linalg.norm(hand.keypoints_px - px[:, :2], axis=1)
            rows.append({
                "name": name,
                "median_px": float(np.median(err)),
                "p90_px": float(np.percentile(err, 90)),
                "z_err": float(np.abs(hand.keypoints_z - px[:, 2]).max()),
                "same_label": hand.handedness == ref["label"],
                "score_err": abs(hand.handedness_score - ref["score"]),
                "hand": hand,
            })
        extra += len(found) - len(used)
    n_ref = sum(len(v) for v in hands_reference.values())
    print(f"\nreference hands {n_ref}, matched {len(rows)}, missed {len(missed)}, extra {extra}; "
          f"worst per-hand median {max(r['median_px'] for r in rows):.3f} px, "
          f"worst per-hand p90 {max(r['p90_px'] for r in rows):.3f} px, "
          f"handedness agrees on {sum(r['same_label'] for r in rows)}/{len(rows)}, "
          f"worst |z| error {max(r['z_err'] for r in rows):.2g}")
    return {"rows": rows, "missed": missed, "extra": extra, "n_ref": n_ref}


@pytest.mark.slow
def test_every_reference_hand_is_found_with_at_most_one_extra(comparison):
    assert comparison["n_ref"] >= 15
    assert comparison["missed"] == []
    assert comparison["extra"] <= 1


def test_keypoints_agree_with_the_official_runtime(comparison):
    for row in comparison["rows"]:
        assert row["median_px"] <= 1.5, row["name"]
        assert row["p90_px"] <= 4.0, row["name"]


def test_handedness_is_labelled_like_the_official_runtime(comparison):
    rows = comparison["rows"]
    agree = sum(r["same_label"] for r in rows)
    assert agree >= 0.9 * len(rows)
    assert {r["hand"].handedness for r in rows} == {"Left", "Right"}
    assert max(r["score_err"] for r in rows) < 0.05


def test_depth_is_scaled_as_mediapipe_reports_it(comparison):
    for row in comparison["rows"]:
        assert row["z_err"] < 0.01, row["name"]


def test_hand_fields_have_documented_shapes_and_ranges(comparison):
    for row in comparison["rows"]:
        hand = row["hand"]
        assert hand.keypoints_px.shape == (21, 2) and hand.keypoints_px.dtype == np.float32
        assert hand.keypoints_z.shape == (21,)
        assert hand.world_m.shape == (21, 3)
        assert 0.5 < hand.score <= 1.0 and 0.5 < hand.presence <= 1.0
        # A real hand spans 10-25 cm; world landmarks are metric, centred near the hand.
        span = float(np.ptp(hand.world_m, axis=0).max())
        assert 0.05 < span < 0.3
        assert np.linalg.norm(hand.world_m.mean(axis=0)) < 0.1
        roi = hand.roi
        assert roi.size_px[0] == pytest.approx(roi.size_px[1])
        assert np.linalg.norm(hand.keypoints_px.mean(axis=0) - roi.center_px) < roi.size_px[0] / 2


def test_world_landmarks_turn_with_the_image(testdata, hand_tracker):
    """World landmarks are in a camera-aligned frame: rotating the photo by 90° rotates
    the world hand by 90° about the optical axis, with its shape unchanged."""
    tracker = hand_tracker(max_hands=1)
    image = cv2.imread(str(testdata / "hands" / "four_0c960166-75b0-4c1b-a3cc-2ddbd5a21703.jpg"))
    upright = tracker.detect(image)[0]
    turned = tracker.detect(cv2.rotate(image, cv2.ROTATE_90_CLOCKWISE))[0]
    # A clockwise turn on screen (v down) maps (x, y) to (-y, x).
    expected = np.column_stack([-upright.world_m[:, 1], upright.world_m[:, 0]])
    assert np.abs(turned.world_m[:, :2] - expected).max() < 0.015
    h = image.shape[0]
    expected_px = np.column_stack([h - 1 - upright.keypoints_px[:, 1], upright.keypoints_px[:, 0]])
    assert np.median(np.linalg.norm(turned.keypoints_px - expected_px, axis=1)) < 3.0


@pytest.mark.slow
def test_the_lite_models_find_nearly_the_same_hands(testdata, hands_reference, model_paths):
    """The reference ran the full models. The lite pair is a smaller network that misses a
    hand the full one finds (call_21de…, a weak palm at 0.60 with the full model; the
    official LiteRT interpreter misses it too), so here the torch port of the lite models
    must agree with LiteRT running them in the same pipeline, and find most reference
    hands."""
    from app.perception import HandTracker

    port = HandTracker("lite", device="cpu", max_hands=2)
    official = HandTracker("lite", max_hands=2, backend="litert")
    found_ref, n_ref = 0, 0
    for name, ref_hands in sorted(hands_reference.items()):
        image = cv2.imread(str(testdata / "hands" / name))
        ours, theirs = port.detect(image), official.detect(image)
        assert len(ours) == len(theirs), name
        for a, b in zip(ours, theirs):
            assert np.median(np.linalg.norm(a.keypoints_px - b.keypoints_px, axis=1)) < 1.5
            assert a.handedness == b.handedness
        for ref in ref_hands:
            n_ref += 1
            px = np.asarray(ref["px"])[:, :2]
            size = float(np.ptp(px, axis=0).max())
            found_ref += any(np.linalg.norm(h.keypoints_px[0] - px[0]) < 0.1 * size for h in ours)
    assert found_ref >= n_ref - 2
