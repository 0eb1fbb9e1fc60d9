"""The scene on W: the table's top is W, objects rest on it where the seed put them, the
bin lies on W, and a missing MJCF says how to fetch it."""

from __future__ import annotations

import numpy as np
import pytest

from app.errors import RobotError
from app.physics.scene import build_scene
from app.physics.world import PhysicsWorld, draw_layout
from app.robot import Workspace
from app.robot.config import WorkspaceConfig


@pytest.mark.slow  # builds the scene (about 2 s)
def test_objects_rest_on_the_table_at_w_where_the_seed_put_them(scene, sawyer_model):
    world = PhysicsWorld(scene, sawyer_model.home_q)
    start = world.reset(7)
    state = world.step(500)                                     # 1 s of physics
    assert state.fault is None and state.time_s == pytest.approx(1.0)
    for before, after, spec in zip(start.objects, state.objects, scene.config.objects):
        assert after.p_W[2] == pytest.approx(spec.size_m / 2, abs=0.002)  # on W's plane
        assert np.linalg.norm(after.p_W[:2] - before.p_W[:2]) < 0.003      # and stays put
        w, h = scene.workspace.size_m
        assert 0 < after.p_W[0] < w and 0 < after.p_W[1] < h
    assert np.max(np.abs(state.arm_q - sawyer_model.home_q)) < 1e-3       # the servos hold
    assert state.bin_W[2] == pytest.approx(0.0, abs=1e-9) and not state.success
    assert state.environment_state().shape == (7 * len(scene.config.objects),)


@pytest.mark.slow  # builds the scene (about 2 s)
def test_a_new_seed_draws_new_poses_and_the_same_seed_the_same(scene):
    bin_a, a = draw_layout(scene, 1)
    bin_b, b = draw_layout(scene, 2)
    bin_c, c = draw_layout(scene, 1)
    assert not np.allclose(bin_a, bin_b) and np.allclose(bin_a, bin_c)
    assert all(np.allclose(p, q) for (p, _), (q, _) in zip(a, c))
    for seed in range(20):                        # objects apart, clear of the bin
        bin_W, placed = draw_layout(scene, seed)
        centres = np.array([p[:2] for p, _ in placed])
        gaps = np.linalg.norm(centres[:, None] - centres[None], axis=-1)
        assert np.all(gaps[np.triu_indices(len(placed), 1)] > scene.config.min_gap_m)
        assert np.all(np.max(np.abs(centres - bin_W), axis=1) > scene.config.bin_size_m / 2)


@pytest.mark.slow  # builds the scene (about 2 s)
def test_gravity_points_into_a_horizontal_table(mjcf_dir):
    T = np.eye(4)
    T[:3, 3] = (0.45, -0.3, -0.1)                  # W on a table 0.1 m below R's origin
    table = WorkspaceConfig(T_robot_workspace=tuple(map(tuple, T)), size_m=(0.4, 0.6))
    sc = build_scene(mjcf_dir, Workspace(table))
    assert np.allclose(sc.model.opt.gravity, [0, 0, -9.81])
    assert sc.model.opt.timestep == 0.002          # 500 Hz


def test_a_missing_mjcf_names_the_fetch_command(tmp_path, sawyer_model):
    with pytest.raises(RobotError, match="handsfree robots fetch sawyer"):
        build_scene(tmp_path, Workspace(sawyer_model.config.workspace))
