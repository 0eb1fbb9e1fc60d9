"""The robust classifier: invariances, and better than the paper's rules on labelled skeletons."""

from __future__ import annotations

import collections
from dataclasses import replace

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from app.errors import InvalidInputError
from app.gestures import GestureClassifier, PaperRules, hand_features
from app.sim.synthetic_hand import NEGATIVE_SHAPES, make_hand, random_pose, skeleton_hand_frame
from app.types import Gesture

LABELS = [Gesture.OPEN, Gesture.INDEX, Gesture.FIST, Gesture.PINCH, *NEGATIVE_SHAPES]
FACING = Rotation.from_matrix(np.diag([1.0, -1.0, -1.0]))  # palm to camera, fingers up

COS_ERROR = 8 * np.finfo(float).eps
"""How far a joint's computed cosine may be off: a dot product over two norms, a few
roundings of unit size each."""
CURL_ATOL_RAD = 3 * np.sqrt(2 * COS_ERROR)
"""How far a finger's curl (three arccos summed) may be off from the same hand moved: an
angle θ = arccos(c) off by δc moves by δc / sin θ, and near 0 or π, where sin θ vanishes,
by up to √(2 δc) (1 - cos θ ≈ θ² / 2): about 6e-8 rad a joint, whatever the CPU's last
digits, instead of a relative 1e-7 that a straight finger (π) exceeds on some CPUs."""


def truth(label) -> Gesture:
    return label if isinstance(label, Gesture) else Gesture.NONE


def labelled_set(seed: int, per_label: int, any_rotation: bool, with_world: bool):
    """(label, hand) pairs: random poses of every label, both hands, noisy keypoints.

    any_rotation: uniform over SO(3); otherwise any in-plane rotation, ±35° of tilt and the
    palm or the back of the hand towards the camera (a camera looking at a pointing hand).
    """
    rng = np.random.default_rng(seed)
    out = []
    for label in LABELS:
        for _ in range(per_label):
            if any_rotation:
                rot = Rotation.random(random_state=int(rng.integers(1 << 31)))
            else:
                rot = (Rotation.from_euler("z", rng.uniform(0, 360), degrees=True)
                       * Rotation.from_euler("xy", rng.uniform(-35, 35, 2), degrees=True)
                       * FACING)
                if rng.random() < 0.5:
                    rot = rot * Rotation.from_euler("y", 180, degrees=True)
            hand = make_hand(random_pose(label, rng), rotation=rot, left=bool(rng.random() < 0.5),
                             center_c_m=(rng.uniform(-0.1, 0.1), rng.uniform(-0.08, 0.08),
                                         rng.uniform(0.4, 0.9)),
                             px_noise=1.5, world_noise_m=0.002, rng=rng, with_world=with_world)
            out.append((label, hand))
    return out


def score(classify, data) -> tuple[float, collections.Counter]:
    confusion = collections.Counter()
    for label, hand in data:
        confusion[(label if isinstance(label, str) else label.name, classify(hand).name)] += 1
    correct = sum(n for (a, b), n in confusion.items()
                  if b == a or (a in NEGATIVE_SHAPES and b == "NONE"))
    return correct / len(data), confusion


def false_commands(confusion) -> int:
    """Hands that are not OPEN/INDEX but were labelled so: they would move the robot."""
    return sum(n for (a, b), n in confusion.items()
               if b in ("OPEN", "INDEX") and a != b)


@pytest.mark.parametrize("any_rotation, with_world", [(True, True), (False, False)],
                         ids=["world-landmarks-any-rotation", "image-only-facing-camera"])
@pytest.mark.slow
def test_robust_beats_paper_rules_on_synthetic_skeletons(any_rotation, with_world):
    data = labelled_set(seed=7, per_label=30, any_rotation=any_rotation, with_world=with_world)
    robust, robust_conf = score(GestureClassifier().classify, data)
    paper, paper_conf = score(PaperRules().classify, data)
    assert robust >= 0.93, robust_conf
    assert robust > paper + 0.3
    # On the paper's own task (OPEN, INDEX, and hands that are neither) it is better too.
    own = [(label, hand) for label, hand in data if label not in (Gesture.FIST, Gesture.PINCH)]
    assert score(GestureClassifier().classify, own)[0] > score(PaperRules().classify, own)[0]
    assert false_commands(robust_conf) <= 0.02 * len(data) < false_commands(paper_conf)


def test_features_are_invariant_to_rotation_scale_and_mirroring():
    rng = np.random.default_rng(3)
    pts3 = skeleton_hand_frame(random_pose(Gesture.PINCH, rng))
    base = hand_features(pts3)
    moved = Rotation.random(random_state=4).apply(pts3 * np.array([-1.0, 1.0, 1.0])) * 2.5 + 1.0
    other = hand_features(moved)
    np.testing.assert_allclose(other.curl_rad, base.curl_rad, rtol=0, atol=CURL_ATOL_RAD)
    np.testing.assert_allclose(other.reach, base.reach, atol=1e-9)
    assert other.pinch_gap == pytest.approx(base.pinch_gap)
    pts2 = pts3[:, :2] * 300.0
    c, s = np.cos(1.1), np.sin(1.1)
    turned = (pts2 * np.array([-1.0, 1.0])) @ np.array([[c, -s], [s, c]]).T * 0.4 + 50.0
    np.testing.assert_allclose(hand_features(turned).curl_rad, hand_features(pts2).curl_rad,
                               rtol=0, atol=CURL_ATOL_RAD)


@pytest.mark.parametrize("gesture", [Gesture.OPEN, Gesture.INDEX, Gesture.FIST, Gesture.PINCH])
def test_each_gesture_both_hands_any_in_plane_angle(gesture, hand_of):
    classifier = GestureClassifier()
    for left in (False, True):
        for angle in range(0, 360, 45):
            rot = Rotation.from_euler("z", angle, degrees=True) * FACING
            for with_world in (True, False):
                hand = hand_of(gesture, seed=angle, rotation=rot, left=left,
                               with_world=with_world)
                assert classifier.classify(hand) is gesture, (left, angle, with_world)


def test_low_presence_is_none_and_bad_keypoints_are_rejected(hand_of):
    hand = hand_of(Gesture.OPEN)
    assert GestureClassifier().classify(replace(hand, presence=0.2)) is Gesture.NONE
    with pytest.raises(InvalidInputError, match="shape"):
        GestureClassifier().classify_points(np.zeros((20, 2)))
    with pytest.raises(InvalidInputError, match="NaN"):
        GestureClassifier().classify_points(np.full((21, 2), np.nan))


def _angle(a: np.ndarray, b: np.ndarray) -> float:
    na, nb = np.linalg.norm(a), np.linalg.norm(b)
    if na < 1e-12 or nb < 1e-12:
        return 0.0
    return float(np.arccos(np.clip(a.dot(b) / (na * nb), -1.0, 1.0)))


def test_curl_and_reach_are_the_joint_angles_and_distances_they_are_documented_as():
    # One finger at a time, as HandFeatures documents them: thumb MCP + IP; long fingers
    # MCP (bone in from the wrist), PIP, DIP. Reach: tip / knuckle distance from the wrist.
    chains = {0: (1, 2, 3, 4), 1: (0, 5, 6, 7, 8), 2: (0, 9, 10, 11, 12),
              3: (0, 13, 14, 15, 16), 4: (0, 17, 18, 19, 20)}
    knuckles = (2, 5, 9, 13, 17)
    rng = np.random.default_rng(5)
    for label in LABELS * 3:
        pts3 = skeleton_hand_frame(random_pose(label, rng)) + rng.normal(0.0, 0.003, (21, 3))
        for pts in (pts3, pts3[:, :2] * 900.0):
            features = hand_features(pts)
            for f, chain in chains.items():
                bones = [pts[b] - pts[a] for a, b in zip(chain, chain[1:])]
                curl = sum(_angle(u, v) for u, v in zip(bones, bones[1:]))
                reach = np.linalg.norm(pts[chain[-1]] - pts[0]) / np.linalg.norm(
                    pts[knuckles[f]] - pts[0])
                assert features.curl_rad[f] == pytest.approx(curl, abs=1e-9)
                assert features.reach[f] == pytest.approx(reach, rel=1e-12)
    still = np.zeros((21, 2))
    still[[8, 12, 16, 20]] = 1.0  # every bone but the last of each finger has no length
    features = hand_features(still)
    assert np.all(features.curl_rad == 0.0) and features.palm_size == 1e-12
