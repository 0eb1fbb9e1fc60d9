"""The control loop: following targets, watchdog hold, latched e-stop, errors, the thread."""

from __future__ import annotations

import time

import numpy as np
import pytest
from conftest import wait_until

from app.errors import SafetyError
from app.robot import RobotController
from app.robot.bridges import SimBridge
from app.robot.controller import Mode

from .conftest import PacedReference

DT = 0.01


@pytest.fixture()
def controller(model, workspace):
    return RobotController(model, workspace)


def _follow(controller, target, t0, seconds):
    t = t0
    for _ in range(int(round(seconds / DT))):
        controller.set_target(target, t)
        controller.tick(t)
        t += DT
    return t


def test_follows_a_target_in_w_and_reports_reached(controller, workspace):
    target = workspace.to_robot([0.35, 0.6, 0.0])
    _follow(controller, target, 0.0, 3.0)
    s = controller.state
    assert s.mode is Mode.FOLLOW and s.reached and not s.clipped
    assert np.linalg.norm(s.tool_position - target) < 1e-3
    assert s.bridge.publishing and s.bridge.commands_sent == 300
    with pytest.raises(ValueError):
        s.q[0] = 1.0                                 # snapshots are read-only


def test_target_outside_w_is_clipped_and_reached(controller, workspace):
    asked = workspace.to_robot([0.6, 0.9, -0.05])   # off the pane and behind the glass
    _follow(controller, asked, 0.0, 3.0)
    s = controller.state
    assert s.clipped and np.allclose(s.requested_target, asked)
    p_W = workspace.to_workspace(s.tool_position)
    m = workspace.config.margin_m
    assert np.allclose(p_W, [0.45 + m, 0.70 + m, 0.0], atol=1e-3)


def test_stale_command_stream_holds_the_robot_within_200_ms(controller, workspace, model):
    far = workspace.to_robot([0.05, 0.65, 0.0])
    t_last = _follow(controller, far, 0.0, 0.6) - DT   # mid-move: the arm is at speed
    assert np.abs(controller.state.qd).max() > 0.05
    t = t_last + DT
    modes, qs = [], []
    while t < t_last + 1.0:
        s = controller.tick(t)
        modes.append((t - t_last, s.mode, s.bridge.publishing))
        qs.append(s.q)
        t += DT
    first_hold = next(dt for dt, mode, _ in modes if mode is Mode.HOLD)
    assert first_hold <= 0.2 + DT + 1e-9
    assert all(not pub for dt, _, pub in modes if dt > 0.2 + DT)   # nothing sent when stale
    # Braking starts at the trip and the arm is at rest well inside 200 ms of it.
    qs = np.array(qs)
    speeds = np.abs(np.diff(qs, axis=0)).max(axis=1) / DT
    rest_at = [dt for (dt, _, _), v in zip(modes[1:], speeds) if v < 1e-9][0]
    assert rest_at <= first_hold + 0.2
    assert np.allclose(qs[-1], qs[-20])              # and it holds there
    assert controller.state.watchdog_stale


def test_estop_stays_latched_until_reset(controller, workspace):
    target = workspace.to_robot([0.1, 0.1, 0.0])
    t = _follow(controller, target, 0.0, 0.3)
    controller.estop("test")
    for _ in range(100):
        s = controller.tick(t)
        t += DT
        with pytest.raises(SafetyError, match="e-stop"):
            controller.set_target(target, t)
    assert s.mode is Mode.ESTOP and s.estop and s.estop_reason == "test" and s.at_rest
    assert not s.bridge.publishing
    with pytest.raises(SafetyError):
        controller.go_home()
    controller.reset()
    q_rest = controller.state.q
    for _ in range(50):                              # reset alone moves nothing
        s = controller.tick(t)
        t += DT
    assert not s.estop and s.mode is Mode.IDLE and np.allclose(s.q, q_rest)
    _follow(controller, target, t, 0.2)              # a fresh target does
    assert controller.state.mode is Mode.FOLLOW
    assert not np.allclose(controller.state.q, q_rest)


def test_nan_target_is_refused_and_the_robot_holds(controller, workspace):
    t = _follow(controller, workspace.to_robot([0.2, 0.2, 0.0]), 0.0, 0.3)
    with pytest.raises(SafetyError, match="NaN"):
        controller.set_target([np.nan, 0.0, 0.5], t)
    for _ in range(60):
        s = controller.tick(t)
        t += DT
    assert s.mode is Mode.HOLD and s.at_rest and "NaN" in s.error


class FlakyBridge(SimBridge):
    """A sim arm whose link fails once."""

    def __init__(self):
        super().__init__()
        self.fail_next = False

    def send(self, q, qd):
        if self.fail_next:
            self.fail_next = False
            raise ConnectionError("link dropped")
        super().send(q, qd)


def test_an_exception_in_a_tick_is_reported_and_the_robot_holds(model, workspace):
    bridge = FlakyBridge()
    controller = RobotController(model, workspace, bridge)
    target = workspace.to_robot([0.3, 0.3, 0.0])
    t = _follow(controller, target, 0.0, 0.3)
    bridge.fail_next = True
    s = controller.tick(t)
    assert "link dropped" in s.error and not s.bridge.publishing
    for _ in range(60):                              # no command until a new target
        s = controller.tick(t)
        t += DT
    assert s.mode is Mode.HOLD and s.at_rest
    _follow(controller, target, t, 0.2)
    assert controller.state.mode is Mode.FOLLOW


def test_go_home_runs_without_a_command_stream(controller, model, workspace):
    t = _follow(controller, workspace.to_robot([0.43, 0.68, 0.0]), 0.0, 4.0)
    controller.hold()
    controller.go_home()
    worst_box = 0.0
    for _ in range(600):
        s = controller.tick(t)
        t += DT
        p_W = workspace.to_workspace(s.tool_position)
        worst_box = max(worst_box, float(np.max(np.r_[workspace.lower_W - p_W,
                                                      p_W - workspace.upper_W])))
    assert np.allclose(s.q, model.home_q, atol=1e-6) and s.at_rest and s.mode is Mode.IDLE
    assert worst_box < 0.002                         # the way home stays inside W too


@pytest.mark.slow
def test_loop_thread_runs_at_100_hz_and_follows(model, workspace):
    controller = RobotController(model, workspace)
    target = workspace.to_robot([0.3, 0.5, 0.05])
    with controller, PacedReference() as reference:
        start = controller.state.tick
        t0 = time.monotonic()
        while time.monotonic() - t0 < 1.5:           # a producer at the camera's 30 Hz
            controller.set_target(target)
            time.sleep(1 / 30)  # time passing: a producer at the camera's 30 Hz
        elapsed = time.monotonic() - t0
        s = controller.state
    rate = (s.tick - start) / elapsed
    # 100 Hz, or as close as an idle loop paced the same way gets on this machine now.
    assert rate >= 0.9 * min(100.0, reference.rate_hz), (rate, reference.rate_hz)
    assert rate <= 101.0
    assert s.mode is Mode.FOLLOW and s.error is None
    assert np.linalg.norm(s.tool_position - target) < 0.05
    assert not controller.running


def _distance_to_segment(p, a, b):
    ab = b - a
    t = np.clip((p - a) @ ab / max(ab @ ab, 1e-18), 0.0, 1.0)
    return float(np.linalg.norm(p - (a + t * ab)))


@pytest.mark.slow
def test_tool_moves_in_straight_lines_and_never_leaves_w(controller, workspace, model, sawyer):
    rng = np.random.default_rng(11)
    lo, hi = workspace.lower_W, workspace.upper_W
    t = 0.0
    worst_line, worst_box, speeds = 0.0, 0.0, []
    for _ in range(8):                               # jumps between random points of W
        target = workspace.to_robot(rng.uniform(workspace.lower_W, workspace.upper_W))
        start = controller.state.tool_position.copy()
        prev = start
        for _ in range(250):
            controller.set_target(target, t)
            s = controller.tick(t)
            t += DT
            tool = s.tool_position
            worst_line = max(worst_line, _distance_to_segment(tool, start, target))
            p_W = workspace.to_workspace(tool)
            worst_box = max(worst_box, float(np.max(np.r_[lo - p_W, p_W - hi])))
            speeds.append(np.linalg.norm(tool - prev) / DT)
            prev = tool
        assert s.reached
    # within 10 mm of the straight line: the tool point sits 0.109 m out of the flange,
    # between the fingertips, so the limiter's joint-space lag swings it further (8 mm
    # measured here; the flange stayed within 5 mm)
    assert worst_line < 0.010
    assert worst_box < 0.002                         # never more than 2 mm outside W's box
    assert max(speeds) <= sawyer.tool_speed_limit * 1.02


class _InterruptedSafety:
    """A safety stage that lets ``interrupt`` run while it checks (as another thread might)."""

    def __init__(self, inner, interrupt):
        self.inner, self.interrupt = inner, interrupt

    def check(self, target):
        checked = self.inner.check(target)
        interrupt, self.interrupt = self.interrupt, None
        if interrupt is not None:
            interrupt()
        return checked


def test_an_estop_during_set_target_is_not_overtaken_by_the_target(controller, workspace):
    target = workspace.to_robot([0.2, 0.2, 0.0])
    t = _follow(controller, target, 0.0, 0.3)
    controller.safety = _InterruptedSafety(controller.safety, lambda: controller.estop("race"))
    with pytest.raises(SafetyError, match="e-stop"):
        controller.set_target(target, t)
    controller.reset()
    s = controller.tick(t + DT)                      # reset alone moves nothing
    assert s.mode is Mode.HOLD and not s.bridge.publishing


def test_a_new_w_during_set_target_checks_the_target_against_it(controller, workspace, sawyer):
    from dataclasses import replace

    from app.robot import Workspace
    T = np.array(sawyer.workspace.T_robot_workspace)
    T[:3, 3] += 0.2 * T[:3, 0]                       # W moved 20 cm along its x axis
    moved = Workspace(replace(sawyer.workspace,
                              T_robot_workspace=tuple(tuple(r) for r in T.tolist())))
    target = workspace.to_robot([0.05, 0.3, 0.0])    # in the old W, outside the new one
    assert not moved.contains(target)
    controller.safety = _InterruptedSafety(controller.safety,
                                           lambda: controller.set_workspace(moved))
    controller.set_target(target, 0.0)
    s = controller.tick(0.0)
    assert s.mode is Mode.FOLLOW and s.clipped and moved.contains(s.target)


@pytest.mark.parametrize("bad_time", [np.nan, np.inf])
def test_a_non_finite_target_time_is_refused_and_the_robot_holds(controller, workspace,
                                                                 bad_time):
    target = workspace.to_robot([0.2, 0.2, 0.0])
    t = _follow(controller, target, 0.0, 0.3)
    with pytest.raises(SafetyError, match="finite"):
        controller.set_target(target, bad_time)     # would keep the watchdog fresh for ever
    for _ in range(60):                              # no stream: the robot must hold
        s = controller.tick(t)
        t += DT
    assert s.mode is Mode.HOLD and s.at_rest and s.watchdog_stale and "finite" in s.error


def test_set_workspace_works_with_the_axis_task_off(model, workspace):
    from app.robot import ControllerConfig, IKConfig
    controller = RobotController(model, workspace,
                                 config=ControllerConfig(ik=IKConfig(axis_weight=0.0)))
    controller.set_workspace(workspace)              # nothing to re-aim: no error
    assert controller.ik.tool_axis_target is None
    _follow(controller, workspace.to_robot([0.2, 0.3, 0.0]), 0.0, 0.2)
    assert controller.state.mode is Mode.FOLLOW and controller.state.error is None


class _StatusFailsOnce(SimBridge):
    """A bridge whose status report raises once: outside the tick's own error handling."""

    def __init__(self) -> None:
        super().__init__()
        self.fail = False

    def status(self):
        if self.fail:
            self.fail = False
            raise RuntimeError("status read failed")
        return super().status()


def test_the_loop_thread_outlives_a_failure_outside_the_tick_handler(model, workspace):
    bridge = _StatusFailsOnce()
    controller = RobotController(model, workspace, bridge)
    controller.start()
    try:
        wait_until(lambda: controller.state.tick > 0, 2.0, "the control loop running")
        bridge.fail = True
        wait_until(lambda: not bridge.fail, 2.0, "the loop reaching the failing call")
        tick = controller.state.tick
        wait_until(lambda: controller.state.tick > tick, 2.0,
                   "the control loop ticking on after the failure")
        assert "status read failed" in controller.state.error
    finally:
        controller.stop()


def test_a_target_stamped_in_the_future_is_refused_and_the_robot_holds(model, workspace):
    """A stamp 3 s ahead of the clock would keep the 200 ms watchdog fresh for 3 s."""
    clock = [100.0]
    controller = RobotController(model, workspace, clock=lambda: clock[0])
    target = workspace.to_robot([0.2, 0.2, 0.0])
    for _ in range(30):
        controller.set_target(target, clock[0])
        controller.tick(clock[0])
        clock[0] += DT
    controller.set_target(target, clock[0] + 0.02)   # within the tolerance: a clock's jitter
    with pytest.raises(SafetyError, match="ahead"):
        controller.set_target(target, clock[0] + 3.0)
    for _ in range(60):                              # 0.6 s without a valid target
        s = controller.tick(clock[0])
        clock[0] += DT
    assert s.mode is Mode.HOLD and s.at_rest and s.watchdog_stale and "ahead" in s.error


@pytest.mark.parametrize("period", [float("inf"), float("nan"), 0.0, -1.0])
def test_a_watchdog_period_that_never_expires_is_refused(model, workspace, period):
    from app.errors import InvalidInputError
    from app.robot import ControllerConfig, SafetyConfig

    with pytest.raises(InvalidInputError, match="watchdog"):
        RobotController(model, workspace,
                        config=ControllerConfig(safety=SafetyConfig(watchdog_timeout_s=period)))
