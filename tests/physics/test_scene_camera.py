"""The scene camera renders the physics scene offscreen; without an offscreen OpenGL it is
off with a one-line note, never a crash, and the recording goes on without its video."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest
from conftest import missing

from app.physics.bridge import MujocoBridge
from app.physics.recording import SceneRecording
from app.physics.scene_camera import SceneCamera
from app.physics.world import PhysicsWorld

pytestmark = pytest.mark.slow  # builds the scene (about 2 s)


def _first_render(camera: SceneCamera, world: PhysicsWorld) -> np.ndarray:
    """The camera's first image of ``world``; without an offscreen OpenGL the test skips
    (fails in CI, which installs it)."""
    image = camera.render_now(world.state)
    if image is None:
        missing(f"no offscreen OpenGL here: {camera.note}")
    return image


def test_without_opengl_the_camera_is_off_with_a_note(scene, sawyer_model, monkeypatch, capsys):
    def no_gl(*args, **kwargs):
        raise RuntimeError("eglInitialize failed")

    monkeypatch.setattr(mujoco, "Renderer", no_gl)
    bridge = MujocoBridge(PhysicsWorld(scene, sawyer_model.home_q))
    recording = SceneRecording(bridge)
    assert recording.camera is None
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "scene camera off" in err and "libegl1" in err
    sample = recording.sample()
    assert sample.image_rgb is None and sample.environment_state.shape == (28,)
    camera = SceneCamera(scene, bridge.state)
    assert camera.render_now(bridge.state()) is None and "eglInitialize" in camera.note


def test_the_camera_sees_the_objects_move(scene, sawyer_model):
    world = PhysicsWorld(scene, sawyer_model.home_q)
    camera = SceneCamera(scene, lambda: world.state)
    try:
        before = _first_render(camera, world)
        adr = scene.object_qpos[0]
        world.data.qpos[adr:adr + 3] += scene.workspace.T_robot_workspace[:3, 0] * 0.15
        world.step(1)
        after = camera.render_now(world.state)
    finally:
        camera.close()
    assert before.shape == (240, 320, 3) and before.std() > 5
    assert np.abs(after.astype(int) - before.astype(int)).sum(axis=2).astype(bool).mean() > 0.002


def test_the_camera_follows_a_table_rebuilt_on_a_new_w(scene, sawyer_model, mjcf_dir):
    from dataclasses import replace

    from app.physics.scene import build_scene
    from app.robot import Workspace

    world = PhysicsWorld(scene, sawyer_model.home_q)
    camera = SceneCamera(scene, lambda: world.state)
    try:
        before = _first_render(camera, world)
        T = np.array(scene.workspace.T_robot_workspace)
        T[:3, 3] += (0.0, 0.08, 0.06)
        moved = Workspace(replace(scene.workspace.config, T_robot_workspace=tuple(
            tuple(float(v) for v in row) for row in T)))
        world.replace_scene(build_scene(mjcf_dir, moved, scene.config), world.state.seed)
        after = camera.render_now(world.state)
    finally:
        camera.close()
    assert camera.scene is world.scene and camera.scene is not scene
    assert np.abs(after.astype(int) - before.astype(int)).sum(axis=2).astype(bool).mean() > 0.02
