"""PlaCo IK over the robot workspace W: accuracy, limits, unreachable targets."""

from __future__ import annotations

import numpy as np
import pytest

from app.errors import InvalidInputError
from app.robot import IKConfig, IKSolver


@pytest.mark.slow
def test_500_random_targets_on_w_are_solved_within_1mm(model, workspace, ik):
    rng = np.random.default_rng(2026)
    w, h = workspace.size_m
    lo, hi = workspace.config.normal_range_m
    p_W = np.c_[rng.uniform(0, w, 500), rng.uniform(0, h, 500), rng.uniform(lo, hi, 500)]
    p_W[:250, 2] = 0.0                              # half exactly on the pane
    errors, inside = [], []
    for target in workspace.to_robot(p_W):
        result = ik.solve(target, model.home_q)
        errors.append(result.error_m)
        inside.append(model.within_limits(result.q))
        # The reported error is the truth by the independent FK.
        assert np.linalg.norm(model.tool_position(result.q) - target) == pytest.approx(
            result.error_m, abs=1e-6)
    errors = np.array(errors)
    assert np.mean(errors <= 1e-3) >= 0.99
    assert all(inside)


def test_tool_axis_is_kept_normal_to_w(model, workspace, ik):
    for p in ([0.02, 0.02, 0.0], [0.43, 0.68, 0.0], [0.2, 0.35, 0.1]):
        result = ik.solve(workspace.to_robot(p), model.home_q)
        assert result.reached
        axis = model.fk(result.q)[:3, 2]
        assert np.degrees(np.arccos(np.clip(axis @ -workspace.normal_R, -1, 1))) < 1.0


def test_seed_from_previous_solution_converges_fast(model, workspace, ik):
    a = ik.solve(workspace.to_robot([0.2, 0.3, 0.0]), model.home_q)
    b = ik.solve(workspace.to_robot([0.205, 0.3, 0.0]), a.q)
    assert b.reached and b.iterations < a.iterations and b.iterations <= 10


def test_unreachable_target_gives_the_nearest_pose_without_a_jump(model, ik):
    cfg = ik.config
    seed = model.home_q
    far = np.array([2.0, 0.0, 0.3])                 # 2 m away: beyond Sawyer's reach
    result = ik.solve(far, seed)
    assert not result.reached
    bound = result.iterations * cfg.dt_s * ik.velocity_limits
    assert np.all(np.abs(result.q - seed) <= bound + 1e-9)
    assert model.within_limits(result.q)
    # Keep asking: the arm stretches toward the target and settles, the error never grows.
    errors = [result.error_m]
    q = result.q
    for _ in range(20):
        result = ik.solve(far, q)
        assert np.all(np.abs(result.q - q) <= cfg.max_iterations * cfg.dt_s * ik.velocity_limits)
        errors.append(result.error_m)
        q = result.q
    assert all(b <= a + 1e-6 for a, b in zip(errors, errors[1:]))
    # Settled, not flipping back and forth at the singular stretched pose.
    again = ik.solve(far, q)
    assert np.abs(again.q - q).max() < 1e-4 and again.iterations < cfg.max_iterations
    tool = model.tool_position(q)
    # Nearest reachable: the tool lies on the line toward the target, at full stretch.
    direction = (far - tool) / np.linalg.norm(far - tool)
    shoulder = model.fk(q, "right_l1")[:3, 3]
    assert np.linalg.norm(tool - shoulder) > 0.85
    assert direction @ (far - shoulder) / np.linalg.norm(far - shoulder) > 0.95


def test_target_sweeping_out_of_reach_moves_smoothly(model, ik):
    q = model.home_q
    step_bound = ik.config.max_iterations * ik.config.dt_s * ik.velocity_limits
    previous = q
    for x in np.linspace(0.6, 1.6, 60):             # crosses the edge of the reach
        result = ik.solve(np.array([x, 0.0, 0.3]), previous, max_iterations=10)
        assert np.all(np.abs(result.q - previous) <= 10 * ik.config.dt_s * ik.velocity_limits
                      + 1e-9)
        assert np.all(np.abs(result.q - previous) <= step_bound)
        previous = result.q
    assert not result.reached


@pytest.mark.parametrize("bad", [[np.nan, 0, 0], [0, np.inf, 0], [1, 2], "abc"])
def test_bad_targets_are_refused(model, ik, bad):
    with pytest.raises((InvalidInputError, ValueError)):
        ik.solve(bad, model.home_q)


def test_seed_outside_limits_is_clipped_not_followed(model, workspace):
    ik = IKSolver(model, IKConfig(axis_weight=0.0))
    seed = model.home_q.copy()
    seed[1] = 5.0                                   # beyond right_j1's 2.2824 upper limit
    result = ik.solve(workspace.center_R, seed)
    assert model.within_limits(result.q)
