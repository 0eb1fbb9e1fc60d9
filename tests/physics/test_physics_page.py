"""The served page with ``--bridge mujoco``: the table, the bin and the objects are drawn at
their physics poses and follow them; the Scene folder shows the task, what the gripper
holds and the success; only the viewer in control may start a new episode."""

from __future__ import annotations

import time
from types import SimpleNamespace

import numpy as np
import pytest
from apphelpers import free_port, wait_until  # noqa: E402 (tests/apphelpers.py)

from app.config import AppConfig, ServerConfig, SourceConfig  # noqa: E402

pytestmark = pytest.mark.slow  # a served app with the physics: about 20 s


@pytest.fixture(scope="module")
def physics_app(sawyer_meshes):
    from app.ui import TeleopApp

    cfg = AppConfig(server=ServerConfig(port=free_port(), api_port=free_port(), estop_port=0),
                    source=SourceConfig(spec="demo"), bridge="mujoco")
    app = TeleopApp(cfg)
    app.start()
    yield app
    app.stop()


def test_the_page_draws_the_scene_and_shows_the_task_succeed(physics_app):
    app = physics_app
    nodes = app.physics_view.nodes
    assert {"/physics/table", "/physics/bin_floor", "/physics/red_cube_geom",
            "/physics/yellow_cylinder_geom"} <= set(nodes)
    start = app.session.physics.state().object("red_cube").p_R
    cube = nodes["/physics/red_cube_geom"]
    wait_until(lambda: np.allclose(cube.position, start, atol=1e-3), 10.0,
               "the drawn cube at its physics pose (the UI thread's first refresh)")
    assert "put the red cube in the bin" in app.physics_panel.view.text
    app.session.robot.set_enabled(True)                # the deadman, as the controller would
    held = []

    def succeeded() -> bool:
        held.append("holding the red cube" in app.physics_panel.view.text)
        return app.physics_panel.view.success
    wait_until(succeeded, 180.0, "the scripted pick-and-place's success")
    assert "Success" in app.physics_panel.view.text
    assert any(held)                                    # the grasp indicator showed it
    now = app.session.physics.state().object("red_cube").p_R
    assert np.linalg.norm(now - start) > 0.05           # the drawn cube moved with it
    wait_until(lambda: np.allclose(                     # a few page updates later
        cube.position, app.session.physics.state().object("red_cube").p_R, atol=2e-3),
        5.0, "the drawn cube at the physics pose")


def test_only_the_viewer_in_control_starts_a_new_episode(physics_app):
    app = physics_app
    before = app.session.physics.state().episode
    app.arbiter.take_viewer(101)
    app.physics_panel.new_episode(SimpleNamespace(client_id=202, client=None))  # not in control
    time.sleep(0.2)  # time passing: nothing starts meanwhile
    assert app.session.physics.state().episode == before
    app.physics_panel.new_episode(SimpleNamespace(client_id=101, client=None))
    wait_until(lambda: app.session.physics.state().episode != before, 5.0, "a new episode")
    assert app.session.physics.state().episode == before + 1
    assert not app.session.physics.state().success


def test_a_recalibrated_w_moves_the_drawn_table_bin_and_objects_onto_it(physics_app):
    from dataclasses import replace

    import mujoco

    app = physics_app
    profile = app.mapper.profile
    old_scene = app.session.physics.world.scene
    app.session.switch_profile(profile)                # the same W: nothing to rebuild
    assert app.session.physics.pending_scene is None and app.session.scene_note is None
    T = np.array(profile.robot.T_robot_workspace, float)
    T[:3, 3] += (0.0, 0.05, 0.04)                        # W 5 cm aside and 4 cm up
    app.session.robot.set_enabled(False)
    app.session.switch_profile(replace(profile, robot=replace(profile.robot,
                                                               T_robot_workspace=T)))
    if app.session.scene_note:                          # the gripper held the cube just now
        assert "next episode" in app.session.scene_note
        app.session.new_episode()
    wait_until(lambda: app.physics_view.nodes.get("/physics/table") is not None
               and app.session.physics.world.scene is not old_scene, 20.0,
               "the table rebuilt")
    scene = app.session.physics.world.scene
    data = mujoco.MjData(scene.model)
    mujoco.mj_forward(scene.model, data)
    table = data.geom_xpos[scene.table_geom]
    wait_until(lambda: (node := app.physics_view.nodes.get("/physics/table")) is not None
               and np.allclose(node.position, table, atol=1e-6), 10.0,
               "the page drawing the new table")  # its nodes are replaced meanwhile
    assert np.allclose(table - old_scene.model.geom_pos[old_scene.table_geom], (0, 0.05, 0.04),
                       atol=1e-6)

    def objects_drawn() -> bool:  # a few page updates later, on the new table
        nodes = app.physics_view.nodes
        return all((node := nodes.get(f"/physics/{pose.name}_geom")) is not None
                   and np.allclose(node.position, pose.p_R, atol=3e-3)
                   for pose in app.session.physics.state().objects)
    wait_until(objects_drawn, 5.0, "the objects drawn at their physics poses")
    state = app.session.physics.state()
    for pose in state.objects:                           # the objects drawn on the new table
        assert abs(scene.workspace.to_workspace(pose.p_R)[2]) < 0.05
