"""Episodes recorded with the physics hold what a policy learns from: the objects' poses
(``observation.environment_state``), ``next.reward`` / ``next.success`` / ``next.done``
from the task's success test, and the MuJoCo-rendered scene camera as a second video key
beside the operator's camera; a LeRobot-compatible reader and ``handsfree dataset`` read
them."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from conftest import wait_until

sys.path.insert(0, str(Path(__file__).parents[1] / "record"))
from readers import decode_at, info, load_episodes, load_frames  # noqa: E402

from app.config import AppConfig, SourceConfig  # noqa: E402
from app.record import lerobot_layout as L  # noqa: E402
from app.record.inspect import check  # noqa: E402
from app.teleop.session import TeleopSession  # noqa: E402

pytestmark = pytest.mark.slow  # records a scripted pick-and-place in real time


def _record_episode(session: TeleopSession, timeout_s: float = 180.0) -> None:
    recorder = session.episode_recorder
    recorder.start("put the red cube in the bin")
    wait_until(lambda: session.physics.state().success, timeout_s, "the task's success")
    frames = recorder.status.frames
    wait_until(lambda: recorder.status.frames >= frames + 5, 10.0,
               "a few frames of success recorded")
    recorder.stop()
    assert session.episode_recorder.drain(60)


def test_a_recorded_pick_and_place_holds_poses_rewards_and_both_videos(tmp_path):
    root = tmp_path / "ds"
    session = TeleopSession(AppConfig(bridge="mujoco", source=SourceConfig(spec="demo"),
                                      dataset=root))
    session.new_episode(seed=4)
    session.robot.set_enabled(True)
    session.start()
    try:
        assert session.scene_recording is not None
        camera_on = session.scene_recording.camera is not None
        _record_episode(session)
    finally:
        session.stop()
    features = info(root)["features"]
    assert features[L.ENV_STATE_KEY]["shape"] == [28]   # 4 objects × (x, y, z, quaternion)
    assert features[L.ENV_STATE_KEY]["names"][:3] == ["red_cube.x", "red_cube.y", "red_cube.z"]
    frames = load_frames(root)
    n = len(frames)
    assert n > 60
    env = np.array(frames[L.ENV_STATE_KEY], np.float32)
    red = env[:, :3]
    assert np.linalg.norm(red[-1] - red[0]) > 0.05     # the cube moved, as recorded
    success = np.array(frames[L.SUCCESS_KEY])
    reward = np.array(frames[L.REWARD_KEY])
    done = np.array(frames[L.DONE_KEY])
    assert not success[0] and success[-1] and np.all(reward == success.astype(np.float32))
    assert done[-1] and not np.any(done[:-1])
    assert check(root) == []                             # handsfree dataset check's test
    if not camera_on:
        pytest.skip("no offscreen OpenGL here: the scene camera was off (poses checked)")
    assert features[L.SCENE_CAMERA_KEY]["shape"] == [240, 320, 3]
    episodes = load_episodes(root)
    assert episodes.loc[0, f"videos/{L.SCENE_CAMERA_KEY}/to_timestamp"] == pytest.approx(
        n / info(root)["fps"])
    video = root / "videos" / L.SCENE_CAMERA_KEY / "chunk-000" / "file-000.mp4"
    first, last = decode_at(video, [0.0, (n - 1) / info(root)["fps"]])
    assert first.shape == (240, 320, 3) and first.std() > 5   # a picture, not a blank
    assert np.abs(first.astype(int) - last.astype(int)).mean() > 1   # the scene changed
    out = subprocess.run([sys.executable, "-m", "app.cli", "dataset", "info", str(root)],
                         capture_output=True, text=True, timeout=60)
    assert out.returncode == 0, out.stderr
    for key in (L.SCENE_CAMERA_KEY, L.ENV_STATE_KEY, L.SUCCESS_KEY, L.REWARD_KEY, L.DONE_KEY):
        assert key in out.stdout
