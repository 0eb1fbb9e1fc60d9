"""A recalibrated W moves the physics table: the session rebuilds the scene on the new W
(the table's top face = W, the objects and the bin re-placed on it) as a new episode with
the robot held; while the gripper holds an object it waits for the next episode and says
so. Headless: a :class:`TeleopSession` whose physics is stepped here."""

from __future__ import annotations

from dataclasses import replace

import mujoco
import numpy as np
import pytest

from app.config import AppConfig, SourceConfig
from app.robot import Workspace

pytestmark = pytest.mark.slow  # builds the MuJoCo scene three times (about 2 s each)


@pytest.fixture
def session(sawyer_meshes):
    from app.teleop.session import TeleopSession

    s = TeleopSession(AppConfig(source=SourceConfig(spec="demo"), bridge="mujoco"))
    yield s
    s.stop()


def moved(profile, shift_R=(0.0, 0.06, 0.05), yaw_rad=0.2):
    """``profile`` with W shifted by ``shift_R`` [m] and turned ``yaw_rad`` about R's z."""
    T = np.array(profile.robot.T_robot_workspace, float)
    c, s = np.cos(yaw_rad), np.sin(yaw_rad)
    Rz = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    T[:3, :3] = Rz @ T[:3, :3]
    T[:3, 3] += shift_R
    return replace(profile, robot=replace(profile.robot, T_robot_workspace=T))


def assert_table_on(scene, workspace: Workspace) -> None:
    """The table geom's top face is ``workspace``'s rectangle (centre, normal, size)."""
    m, g = scene.model, scene.table_geom
    half = m.geom_size[g]
    w, h = workspace.size_m
    data = mujoco.MjData(m)
    mujoco.mj_forward(m, data)
    R = data.geom_xmat[g].reshape(3, 3)
    top_centre = data.geom_xpos[g] + R[:, 2] * half[2]
    assert np.allclose(top_centre, workspace.center_R, atol=1e-6)
    assert np.allclose(R, workspace.T_robot_workspace[:3, :3], atol=1e-6)
    assert np.allclose(2 * half[:2], (w, h), atol=1e-9)


def settle(session, seconds: float = 1.0):
    """Step the physics ``seconds`` of simulated time (the robot held at its servo target)."""
    state = None
    for _ in range(int(seconds / 0.01)):
        state = session.physics.advance(5)
    return state


def assert_objects_rest_on(state, workspace: Workspace) -> None:
    w, h = workspace.size_m
    for pose in state.objects:
        p_W = workspace.to_workspace(pose.p_R)
        assert 0 < p_W[0] < w and 0 < p_W[1] < h, (pose.name, p_W)
        size = next(o.size_m for o in state.scene.config.objects if o.name == pose.name)
        assert p_W[2] == pytest.approx(size / 2, abs=3e-3), (pose.name, p_W)
    assert abs(workspace.to_workspace(state.bin_R)[2]) < 1e-6


def test_a_new_w_rebuilds_the_table_there_with_the_objects_on_it(session):
    from app.teleop.operator import workspace_for

    physics = session.physics
    old_scene = physics.world.scene
    before = physics.state()
    profile = moved(session.mapper.profile)
    new_W = Workspace(workspace_for(session.robot_model.config, profile))
    assert not np.allclose(new_W.center_R, old_scene.workspace.center_R, atol=0.02)
    session.robot.set_enabled(True)
    session.switch_profile(profile)
    view = session.robot.view()
    assert view.holding and "rebuilt" in view.reason
    assert physics.pending_scene is not None and session.scene_note is None
    # targets meanwhile are not followed: the robot holds until the physics has the table
    session.pick_place.set_target(new_W.to_robot(np.array([0.2, 0.3, 0.12])), 0.0)
    assert "rebuilt" in session.robot.view().reason
    state = settle(session)
    session.pick_place.set_target(new_W.to_robot(np.array([0.2, 0.3, 0.12])), 0.0)
    assert session.robot.view().reason == ""                   # followed again
    assert physics.pending_scene is None and state.scene is physics.world.scene
    assert state.scene is not old_scene and state.episode == before.episode + 1
    assert_table_on(state.scene, new_W)
    assert_objects_rest_on(state, new_W)
    assert state.fault is None
    assert np.allclose(state.arm_q, session.robot_model.config.home_q, atol=0.02)
    # the same W again: nothing to rebuild
    session.switch_profile(profile)
    assert physics.pending_scene is None and session.scene_note is None


def test_while_an_object_is_held_the_table_waits_for_the_next_episode_and_says_so(
        session, monkeypatch):
    from app.teleop.operator import workspace_for

    physics = session.physics
    old_scene = physics.world.scene
    held = replace(physics.state(), grasped="red_cube")
    monkeypatch.setattr(physics, "state", lambda: held)    # the gripper holds the cube
    profile = moved(session.mapper.profile)
    session.switch_profile(profile)
    assert physics.pending_scene is None and physics.world.scene is old_scene
    assert "holds the red cube" in session.scene_note and "New episode" in session.scene_note
    monkeypatch.undo()
    session.new_episode()                                   # the operator's next episode
    assert physics.pending_scene is not None and session.scene_note is None
    state = settle(session)
    new_W = Workspace(workspace_for(session.robot_model.config, profile))
    assert_table_on(state.scene, new_W)
    assert_objects_rest_on(state, new_W)
