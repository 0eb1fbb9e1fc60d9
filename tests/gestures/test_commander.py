"""Commander: frame sequences of synthetic hands, exact frame counts, re-arm, stop, clutch."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from app.errors import ConfigError
from app.gestures import Commander, CommanderConfig, DebounceConfig, DepthConfig
from app.sim.synthetic_hand import SyntheticCamera, make_hand, moved, random_pose
from app.types import INDEX_TIP, Gesture

DT = 1.0 / 30.0
EXACT = DebounceConfig(1, 1)


class Driver:
    """Feeds a commander one frame at a time at 30 fps."""

    def __init__(self, commander: Commander, hand_of) -> None:
        self.commander = commander
        self.t = 0.0
        self.hands = {g: hand_of(g, seed=1) for g in
                      (Gesture.OPEN, Gesture.INDEX, Gesture.FIST, Gesture.PINCH, "four")}
        self.log = []

    def frame(self, what=None, offset=(0.0, 0.0)):
        hands = [] if what is None else [moved(self.hands[what], offset)]
        self.t += DT
        command = self.commander.update(hands, self.t)
        self.log.append(command)
        return command

    def frames(self, what, n, offset=(0.0, 0.0)):
        return [self.frame(what, offset) for _ in range(n)]


def tip(driver: Driver, what, offset=(0.0, 0.0)) -> np.ndarray:
    return driver.hands[what].keypoints_px[INDEX_TIP].astype(np.float64) + offset


def test_discrete_open_then_n_index_frames_pick_the_mean_fingertip(hand_of):
    d = Driver(Commander(CommanderConfig(debounce=EXACT)), hand_of)
    assert not d.frame().armed and d.log[-1].hold
    assert d.frame(Gesture.OPEN).armed
    offsets = [(float(3 * i), float(-2 * i)) for i in range(7)]
    for k, off in enumerate(offsets[:6], start=1):
        c = d.frame(Gesture.INDEX, off)
        assert (c.progress, c.frames_to_pick, c.new_target, c.target_px) == (k, 7, False, None)
        assert c.progress_fraction == pytest.approx(k / 7)
    c = d.frame(Gesture.INDEX, offsets[6])
    assert c.new_target and not c.armed and c.progress == 0 and c.segment == 1
    expected = np.mean([tip(d, Gesture.INDEX, off) for off in offsets], axis=0)
    np.testing.assert_allclose(c.target_px, expected, atol=1e-4)
    # Holding INDEX longer does nothing new: a new move needs the open hand again.
    for c in d.frames(Gesture.INDEX, 20, (40.0, 0.0)):
        assert not c.new_target and c.progress == 0
        np.testing.assert_allclose(c.target_px, expected, atol=1e-4)
    d.frame(Gesture.OPEN)
    cs = d.frames(Gesture.INDEX, 7, (40.0, 0.0))
    assert [c.new_target for c in cs] == [False] * 6 + [True]
    np.testing.assert_allclose(cs[-1].target_px, tip(d, Gesture.INDEX, (40.0, 0.0)), atol=1e-4)
    assert cs[-1].segment == 2


def test_discrete_run_must_be_consecutive(hand_of):
    d = Driver(Commander(CommanderConfig(debounce=EXACT)), hand_of)
    d.frame(Gesture.OPEN)
    assert [c.progress for c in d.frames(Gesture.INDEX, 4)] == [1, 2, 3, 4]
    assert d.frame(None).progress == 0  # hand lost: the run restarts, still armed
    assert d.log[-1].armed
    assert d.frame("four").progress == 0
    cs = d.frames(Gesture.INDEX, 7, (10.0, 10.0))
    assert [c.progress for c in cs] == [1, 2, 3, 4, 5, 6, 0] and cs[-1].new_target
    np.testing.assert_allclose(cs[-1].target_px, tip(d, Gesture.INDEX, (10.0, 10.0)), atol=1e-4)


def test_discrete_with_debounce_counts_from_the_confirmed_index_and_skips_glitches(hand_of):
    d = Driver(Commander(CommanderConfig(debounce=DebounceConfig(3, 3))), hand_of)
    assert [c.armed for c in d.frames(Gesture.OPEN, 3)] == [False, False, True]
    cs = d.frames(Gesture.INDEX, 5, (0.0, 0.0))
    assert [c.progress for c in cs] == [0, 0, 1, 2, 3]
    glitch = d.frame("four", (500.0, 500.0))  # one bad frame inside a held INDEX
    assert glitch.gesture is Gesture.INDEX and glitch.progress == 3
    cs = d.frames(Gesture.INDEX, 4, (6.0, 0.0))
    assert [c.progress for c in cs] == [4, 5, 6, 0] and cs[-1].new_target
    expected = np.mean([tip(d, Gesture.INDEX)] * 3 + [tip(d, Gesture.INDEX, (6.0, 0.0))] * 4,
                       axis=0)
    np.testing.assert_allclose(cs[-1].target_px, expected, atol=1e-4)


def test_n_is_editable_at_run_time(hand_of):
    commander = Commander(CommanderConfig(debounce=EXACT))
    d = Driver(commander, hand_of)
    d.frame(Gesture.OPEN)
    d.frames(Gesture.INDEX, 2)
    commander.frames_to_pick = 3  # restarts the count
    cs = d.frames(Gesture.INDEX, 3)
    assert [c.progress for c in cs] == [1, 2, 0] and cs[-1].new_target
    assert cs[-1].frames_to_pick == 3
    with pytest.raises(ConfigError, match="frames_to_pick"):
        commander.frames_to_pick = 0
    with pytest.raises(ConfigError, match="valid choices: discrete, continuous"):
        commander.mode = "joystick"


@pytest.mark.parametrize("mode", ["discrete", "continuous"])
def test_fist_stops_and_holds_until_an_open_hand_rearms(mode, hand_of):
    d = Driver(Commander(CommanderConfig(mode=mode, debounce=EXACT)), hand_of)
    d.frame(Gesture.OPEN)
    c = d.frames(Gesture.INDEX, 7)[-1]
    assert c.target_px is not None
    stop = d.frame(Gesture.FIST)
    assert stop.stop and stop.hold and stop.target_px is None and not stop.armed
    assert not stop.clutch
    for c in d.frames(Gesture.INDEX, 10, (30.0, 0.0)):
        assert c.stop and c.target_px is None and not c.clutch and not c.new_target
    rearmed = d.frame(Gesture.OPEN)
    assert rearmed.armed and not rearmed.stop
    c = d.frames(Gesture.INDEX, 7, (30.0, 0.0))[-1]
    assert c.target_px is not None


def test_continuous_clutch_follows_relative_to_where_it_engaged(hand_of):
    d = Driver(Commander(CommanderConfig(mode="continuous", debounce=EXACT)), hand_of)
    assert not d.frame(Gesture.INDEX).clutch  # not armed yet
    d.frame(Gesture.OPEN)
    c = d.frame(Gesture.INDEX)
    assert c.clutch and c.clutch_started and c.segment == 1 and not c.hold
    np.testing.assert_allclose(c.anchor_px, tip(d, Gesture.INDEX), atol=1e-4)
    np.testing.assert_allclose(c.delta_px, [0.0, 0.0], atol=1e-9)
    path = [d.frame(Gesture.INDEX, (2.0 * i, -1.0 * i)) for i in range(1, 31)]
    assert all(c.clutch and not c.clutch_started for c in path)
    xs = [c.delta_px[0] for c in path]
    assert all(b >= a for a, b in zip(xs, xs[1:]))  # follows the motion, never back
    settled = d.frames(Gesture.INDEX, 60, (60.0, -30.0))[-1]
    np.testing.assert_allclose(settled.delta_px, [60.0, -30.0], atol=1.0)
    np.testing.assert_allclose(settled.target_px - settled.anchor_px, settled.delta_px)
    released = d.frame(Gesture.OPEN, (60.0, -30.0))
    assert not released.clutch and released.hold and released.delta_px is None
    # Engaging again somewhere else starts from zero again: the robot continues from where
    # it was, not from where the hand is.
    again = d.frame(Gesture.INDEX, (-100.0, 50.0))
    assert again.clutch_started and again.segment == 2
    np.testing.assert_allclose(again.delta_px, [0.0, 0.0], atol=1e-9)
    np.testing.assert_allclose(again.anchor_px, tip(d, Gesture.INDEX, (-100.0, 50.0)),
                               atol=1e-4)


def test_pinch_toggles_the_gripper_once_per_pinch(hand_of):
    d = Driver(Commander(CommanderConfig(debounce=DebounceConfig(2, 2))), hand_of)
    d.frames(Gesture.OPEN, 2)
    cs = d.frames(Gesture.PINCH, 5)
    assert [c.gripper_toggled for c in cs] == [False, True, False, False, False]
    assert cs[-1].gripper_closed
    d.frames(Gesture.OPEN, 3)
    assert [c.gripper_toggled for c in d.frames(Gesture.PINCH, 3)] == [False, True, False]
    assert not d.log[-1].gripper_closed
    d.frames(Gesture.FIST, 3)
    assert not any(c.gripper_toggled for c in d.frames(Gesture.PINCH, 4))  # not while stopped


def two_hands(hand_of, presence_right: float, presence_left: float):
    right = dataclasses.replace(hand_of(Gesture.OPEN, seed=2), handedness="Right",
                                presence=presence_right, track_id=0)
    left = dataclasses.replace(moved(hand_of(Gesture.INDEX, seed=3), (100.0, 0.0)),
                               handedness="Left", presence=presence_left, track_id=1)
    return [right, left]


@pytest.mark.parametrize("choice, expected", [("Right", "Right"), ("Left", "Left"),
                                              ("any", "Left")])
def test_one_hand_is_chosen_deterministically(choice, expected, hand_of):
    commander = Commander(CommanderConfig(hand=choice, debounce=EXACT))
    c = commander.update(two_hands(hand_of, 0.8, 0.9), 0.0)
    assert c.handedness == expected
    assert c.raw_gesture is (Gesture.OPEN if expected == "Right" else Gesture.INDEX)
    with pytest.raises(ConfigError, match="valid choices: Right, Left, any"):
        CommanderConfig(hand="both")


def test_another_hand_taking_over_releases_the_clutch(hand_of):
    commander = Commander(CommanderConfig(mode="continuous", hand="any", debounce=EXACT))
    index_a = dataclasses.replace(hand_of(Gesture.INDEX, seed=3), handedness="Left", track_id=4)
    index_b = dataclasses.replace(moved(index_a, (200.0, 0.0)), handedness="Right", track_id=5)
    open_a = dataclasses.replace(hand_of(Gesture.OPEN, seed=3), handedness="Left", track_id=4)
    commander.update([open_a], 0.0)
    assert commander.update([index_a], DT).clutch_started
    c = commander.update([index_b], 2 * DT)  # a different hand, 200 px away
    assert c.clutch_started and c.segment == 2
    np.testing.assert_allclose(c.delta_px, [0.0, 0.0], atol=1e-9)


def test_z_axis_from_hand_depth_is_off_by_default_and_bounded(hand_of):
    camera = SyntheticCamera()
    rng = np.random.default_rng(0)
    poses = {g: random_pose(g, rng) for g in (Gesture.OPEN, Gesture.INDEX)}

    def at(g, depth):
        return [make_hand(poses[g], center_c_m=(0.0, 0.0, depth), camera=camera)]

    for enabled, expected in [(False, 0.0), (True, 0.05 - 0.005)]:
        config = CommanderConfig(mode="continuous", debounce=EXACT,
                                 depth=DepthConfig(enabled=enabled, max_offset_m=0.08))
        commander = Commander(config, K=camera.K)
        commander.update(at(Gesture.OPEN, 0.60), 0.0)
        t = DT
        c = commander.update(at(Gesture.INDEX, 0.60), t)
        assert c.clutch_started and c.dz_m == 0.0
        for _ in range(90):
            t += DT
            c = commander.update(at(Gesture.INDEX, 0.55), t)  # 5 cm nearer the camera
        assert c.dz_m == pytest.approx(expected, abs=0.002)
        assert (c.depth_m is not None) == enabled
        for _ in range(90):
            t += DT
            c = commander.update(at(Gesture.INDEX, 0.30), t)
        assert c.dz_m == pytest.approx(0.08 if enabled else 0.0)  # bounded


def test_commands_are_immutable_and_reported_to_callbacks(hand_of):
    commander = Commander(CommanderConfig(mode="continuous", debounce=EXACT))
    seen = []
    commander.on_update(seen.append)
    commander.update([hand_of(Gesture.OPEN)], 0.0)
    c = commander.update([hand_of(Gesture.INDEX)], DT)
    assert seen == [seen[0], c]
    with pytest.raises(dataclasses.FrozenInstanceError):
        c.clutch = False
    with pytest.raises(ValueError):
        c.target_px[0] = 0.0


def test_time_going_backwards_or_a_bad_fingertip_is_a_clear_error():
    from app.errors import InvalidInputError

    commander = Commander()
    commander.step(Gesture.OPEN, np.array([10.0, 20.0]), 1.0)
    with pytest.raises(InvalidInputError, match="timestamps must increase"):
        commander.step(Gesture.OPEN, np.array([10.0, 20.0]), 1.0)
    with pytest.raises(InvalidInputError, match="fingertip_px"):
        commander.step(Gesture.OPEN, np.array([np.nan, 20.0]), 2.0)


def test_paper_classifier_and_exact_debounce_reproduce_the_paper(hand_of):
    config = CommanderConfig(classifier="paper", debounce=EXACT)
    d = Driver(Commander(config), hand_of)
    d.frame(Gesture.OPEN)
    cs = d.frames(Gesture.INDEX, 7)
    assert [c.new_target for c in cs] == [False] * 6 + [True]
    assert d.frame(Gesture.FIST).raw_gesture is Gesture.NONE  # the paper has no FIST
    with pytest.raises(ConfigError, match="valid choices: robust, paper"):
        CommanderConfig(classifier="neural")


def test_rotated_hands_drive_it_too(hand_of):
    rot = Rotation.from_euler("z", 135, degrees=True) * Rotation.from_matrix(np.diag([1.0, -1, -1]))
    commander = Commander(CommanderConfig(debounce=EXACT))
    commander.update([hand_of(Gesture.OPEN, rotation=rot, left=True)], 0.0)
    cs = [commander.update([hand_of(Gesture.INDEX, rotation=rot, left=True)], (i + 1) * DT)
          for i in range(7)]
    assert cs[-1].new_target


def test_a_fingertip_buffer_reused_by_the_caller_does_not_change_the_pick():
    commander = Commander(CommanderConfig(debounce=EXACT, frames_to_pick=3))
    tip_px = np.zeros(2)  # the caller's buffer, overwritten every frame
    commander.step(Gesture.OPEN, tip_px, 0.0)
    for k in range(3):
        tip_px[:] = (10.0 * k, 20.0 * k)
        c = commander.step(Gesture.INDEX, tip_px, (k + 1) * DT)
    assert c.new_target
    np.testing.assert_allclose(c.target_px, [10.0, 20.0])
