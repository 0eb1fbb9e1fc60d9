"""The Z axis: PnP depth of a synthetic 3-D hand projected at a known depth, and its offset."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from app.errors import InvalidInputError
from app.gestures import DepthAxis, DepthConfig, hand_position
from app.sim.synthetic_hand import SyntheticCamera, make_hand, random_pose
from app.types import Gesture


@pytest.mark.parametrize("depth_m", [0.35, 0.6, 1.0])
@pytest.mark.parametrize("gesture", [Gesture.OPEN, Gesture.INDEX, Gesture.FIST])
def test_pnp_recovers_a_known_depth(depth_m, gesture):
    camera = SyntheticCamera()
    rng = np.random.default_rng(int(depth_m * 100))
    center = np.array([0.06, -0.03, depth_m])
    hand = make_hand(random_pose(gesture, rng), rotation=Rotation.random(random_state=9),
                     center_c_m=center, camera=camera)
    exact = hand_position(hand, camera.K)
    assert exact is not None and exact.reprojection_px < 0.01
    np.testing.assert_allclose(exact.p_camera_m, center, atol=1e-4)
    noisy = make_hand(random_pose(gesture, rng), rotation=Rotation.random(random_state=9),
                      center_c_m=center, camera=camera, px_noise=1.0, world_noise_m=0.001,
                      rng=rng)
    position = hand_position(noisy, camera.K)
    assert position is not None
    assert position.depth_m == pytest.approx(depth_m, rel=0.03)


def test_no_world_landmarks_or_a_bad_fit_gives_no_depth(hand_of):
    camera = SyntheticCamera()
    assert hand_position(hand_of(Gesture.OPEN, with_world=False), camera.K) is None
    hand = hand_of(Gesture.OPEN)
    scrambled = replace(hand, keypoints_px=hand.keypoints_px[::-1].copy())
    assert hand_position(scrambled, camera.K) is None
    with pytest.raises(InvalidInputError, match="camera matrix"):
        hand_position(hand, np.eye(2))


def test_depth_axis_is_off_by_default_then_bounded_with_deadband():
    axis = DepthAxis()
    axis.engage(0.6)
    assert axis.offset_m(0.4) == 0.0
    axis = DepthAxis(DepthConfig(enabled=True, gain=2.0, max_offset_m=0.1, deadband_m=0.005))
    assert axis.offset_m(0.5) == 0.0  # no reference yet
    axis.engage(0.6)
    assert axis.offset_m(0.597) == 0.0
    assert axis.offset_m(0.58) == pytest.approx(2.0 * 0.015)  # nearer the camera: up
    assert axis.offset_m(0.62) == pytest.approx(-2.0 * 0.015)
    assert axis.offset_m(0.2) == pytest.approx(0.1)
    assert axis.offset_m(1.5) == pytest.approx(-0.1)
