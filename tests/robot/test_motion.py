"""The motion limiter: joint speed, acceleration and tool-speed limits; smooth stop."""

from __future__ import annotations

import numpy as np
import pytest

from app.errors import InvalidInputError
from app.robot import JointLimits, MotionLimiter

DT = 0.01


@pytest.fixture()
def limiter(model, sawyer, ik):
    limits = JointLimits(sawyer.velocity_limits, sawyer.acceleration_limits, model.lower,
                         model.upper)
    lim = MotionLimiter(limits, ik.tool_jacobian, sawyer.tool_speed_limit, DT)
    lim.reset(model.home_q)
    return lim


def _run(limiter, goals, ticks_per_goal):
    qs = [limiter.q]
    for goal in goals:
        for _ in range(ticks_per_goal):
            qs.append(limiter.step(goal))
    return np.array(qs)


def test_random_goal_sequence_never_exceeds_any_limit(model, sawyer, limiter):
    rng = np.random.default_rng(7)
    # Goals jump anywhere in the joint range, some held briefly, some long enough to arrive.
    qs = [limiter.q]
    for _ in range(12):
        goal = rng.uniform(model.lower, model.upper)
        qs += [limiter.step(goal) for _ in range(int(rng.integers(5, 150)))]
    qs = np.array(qs)
    v = np.diff(qs, axis=0) / DT
    a = np.diff(v, axis=0) / DT
    vmax, amax = np.array(sawyer.velocity_limits), np.array(sawyer.acceleration_limits)
    assert np.all(np.abs(v) <= vmax * (1 + 1e-9))
    assert np.all(np.abs(a) <= amax * (1 + 1e-6))
    assert np.all(qs >= model.lower - 1e-12) and np.all(qs <= model.upper + 1e-12)
    assert np.abs(v).max() > 0.2                    # it did move


@pytest.mark.slow
def test_tool_speed_stays_under_250_mm_per_s(model, sawyer, limiter, workspace, ik):
    rng = np.random.default_rng(3)
    speeds = []
    for _ in range(6):
        goal = ik.solve(workspace.to_robot(rng.uniform([0, 0, 0], [0.45, 0.7, 0.1])),
                        model.home_q).q
        prev = model.tool_position(limiter.q)
        for _ in range(120):
            tool = model.tool_position(limiter.step(goal))
            speeds.append(np.linalg.norm(tool - prev) / DT)
            prev = tool
    speeds = np.array(speeds)
    assert sawyer.tool_speed_limit == pytest.approx(0.25)
    # The cap holds on the real tool path (finite differences of FK, not the Jacobian).
    assert speeds.max() <= 0.25 * 1.02
    assert speeds.max() > 0.2                       # and the arm does use the speed


def test_arrives_at_the_goal_and_rests(model, limiter):
    goal = model.home_q + np.array([0.3, -0.2, 0.1, 0.2, -0.3, 0.2, 0.5])
    _run(limiter, [goal], 400)
    assert np.allclose(limiter.q, goal, atol=1e-9) and limiter.at_rest


def test_smooth_stop_brakes_within_the_acceleration_limit(model, sawyer, limiter):
    goal = model.home_q + 1.0
    _run(limiter, [goal], 40)                        # moving fast now
    moving = limiter.qd
    assert np.abs(moving).max() > 0.3
    qs = _run(limiter, [None], 100)
    v = np.diff(qs, axis=0) / DT
    a = np.diff(np.vstack([moving, v]), axis=0) / DT
    assert np.all(np.abs(a) <= np.array(sawyer.acceleration_limits) * (1 + 1e-6))
    assert limiter.at_rest
    t_stop = np.max(np.abs(moving) / np.array(sawyer.acceleration_limits))
    first_rest = np.argmax(np.all(np.abs(v) < 1e-12, axis=1))
    assert first_rest * DT <= t_stop + 2 * DT        # stopped as fast as the limits allow
    assert not np.allclose(limiter.q, goal, atol=1e-3)  # it stopped short of the goal


def test_bad_goals_are_refused(limiter):
    with pytest.raises(InvalidInputError):
        limiter.step(np.full(7, np.nan))
    with pytest.raises(InvalidInputError):
        limiter.step(np.zeros(6))


def test_joint_limits_of_another_shape_or_not_positive_are_refused(sawyer, model):
    vel, acc = np.array(sawyer.velocity_limits), np.array(sawyer.acceleration_limits)
    with pytest.raises(InvalidInputError, match="shape"):
        JointLimits(vel, acc[:6], model.lower, model.upper)
    with pytest.raises(InvalidInputError, match="positive"):
        JointLimits(vel * 0, acc, model.lower, model.upper)
    limits = JointLimits(vel, acc, model.lower, model.upper)
    assert not limits.velocity.flags.writeable
