"""LeRobot's own ``LeRobotDataset`` (``lerobot-dataset`` 0.4.4) reads the physics episodes.

Two short episodes recorded with ``--bridge mujoco`` (the scripted operator doing the task,
the scene reset between them) are read in LeRobot's side environment
(``tests/record/lerobot_env.py``, its probe with the physics keys to check): the objects'
poses, ``next.reward`` / ``next.success`` / ``next.done`` come back with the shape and dtype
info.json declares and equal to the parquet, and every frame of both videos, the operator's
camera and the MuJoCo-rendered scene camera, equals PyAV's decode of the same video at the
same time. Where the side environment cannot be built or there is no offscreen OpenGL
(the scene camera is off) this skips; with ``CI`` set it fails.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).parents[1]))
sys.path.insert(0, str(Path(__file__).parents[1] / "record"))
from conftest import missing, wait_until  # noqa: E402
from lerobot_env import BUILD_TIMEOUT_S, PROBE, SideEnvError, ensure  # noqa: E402
from readers import assert_video_matches_pyav, info, load_episodes  # noqa: E402

from app.config import AppConfig, SourceConfig  # noqa: E402
from app.record import lerobot_layout as L  # noqa: E402
from app.teleop.session import TeleopSession  # noqa: E402

REPO_ID = "local/handsfree-physics"
EPISODES = [("put the red cube in the bin", 4, 40), ("and again", 5, 30)]  # task, seed, frames
SCALARS = (L.REWARD_KEY, L.SUCCESS_KEY, L.DONE_KEY)
VIDEOS = (L.CAMERA_KEY, L.SCENE_CAMERA_KEY)
KEYS = (L.ENV_STATE_KEY, *SCALARS, *VIDEOS)


def _record(root: Path) -> None:
    """Record ``EPISODES`` with the physics, each on a scene reset to its seed."""
    session = TeleopSession(AppConfig(bridge="mujoco", source=SourceConfig(spec="demo"),
                                      dataset=root, dataset_repo_id=REPO_ID))
    session.robot.set_enabled(True)
    session.start()
    try:
        assert session.scene_recording is not None
        if session.scene_recording.camera is None:
            missing("no offscreen OpenGL here: the scene camera is off, so the scene video "
                    "cannot be read (install libegl1 and libgl1-mesa-dri, MUJOCO_GL=egl)")
        recorder = session.episode_recorder
        for task, seed, frames in EPISODES:
            session.new_episode(seed=seed)
            recorder.start(task)
            wait_until(lambda n=frames: recorder.status.frames >= n, 60.0,
                       f"{frames} frames recorded", poll_s=0.02)
            recorder.stop()
        assert recorder.drain(60)
    finally:
        session.stop()


def _parquet(root: Path):
    import pandas as pd

    files = sorted((root / "data").glob("chunk-*/file-*.parquet"))
    return pd.concat([pd.read_parquet(f) for f in files], ignore_index=True)


@pytest.mark.slow
@pytest.mark.timeout(BUILD_TIMEOUT_S + 600)
def test_lerobot_reads_the_physics_episodes(tmp_path):
    try:
        python, _ = ensure()
    except SideEnvError as exc:
        missing(f"LeRobot's reader environment could not be built: {exc}")
    root = tmp_path / "ds"
    _record(root)
    out = tmp_path / "lerobot.npz"
    env = {**os.environ, "HF_HUB_OFFLINE": "1", "HF_HOME": str(tmp_path / "hf")}
    done = subprocess.run([str(python), str(PROBE), str(root), REPO_ID, str(out), *KEYS],
                          env=env, capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stderr[-3000:]
    got = np.load(out)
    meta = json.loads(Path(f"{out}.json").read_text())
    features = info(root)["features"]
    ours = _parquet(root).sort_values("index", ignore_index=True)
    n = len(ours)
    assert meta["len"] == n and meta["num_episodes"] == len(EPISODES)
    assert n >= sum(frames for *_, frames in EPISODES)
    np.testing.assert_array_equal(got["index"], np.arange(n))
    np.testing.assert_array_equal(got["episode_index"], ours["episode_index"])
    assert meta["tasks"] == [EPISODES[e][0] for e in ours["episode_index"]]

    # the poses, rewards, successes and done flags: declared shape and dtype (a shape [1]
    # feature is a 0-d tensor in LeRobot, as its timestamp is), values as in the parquet
    for key in (L.ENV_STATE_KEY, *SCALARS):
        declared = features[key]
        shape = [] if declared["shape"] == [1] else declared["shape"]
        assert meta["keys"][key] == {"shape": shape, "dtype": declared["dtype"]}, key
        value = got[f"key:{key}"]
        assert value.dtype == np.dtype(declared["dtype"]) and value.shape == (n, *shape), key
        column = np.stack(ours[key].to_numpy()).astype(declared["dtype"], casting="equiv")
        np.testing.assert_array_equal(value, column.reshape(value.shape), err_msg=key)
    assert features[L.ENV_STATE_KEY]["shape"] == [28]
    for ep in range(len(EPISODES)):     # done on each episode's last frame only
        rows = np.flatnonzero(got["episode_index"] == ep)
        np.testing.assert_array_equal(got[f"key:{L.DONE_KEY}"][rows], rows == rows[-1])
    np.testing.assert_array_equal(got[f"key:{L.REWARD_KEY}"],
                                  got[f"key:{L.SUCCESS_KEY}"].astype(np.float32))

    # both videos: every frame LeRobot decoded is PyAV's frame at the same time
    episodes = load_episodes(root)
    for key in VIDEOS:
        height, width, channels = features[key]["shape"]
        assert meta["keys"][key] == {"shape": [channels, height, width], "dtype": "float32"}
        frames = got[f"key:{key}"]
        assert frames.shape == (n, height, width, channels)
        assert_video_matches_pyav(root, episodes, key, frames, got["episode_index"],
                                  got["timestamp"])
    scene = got[f"key:{L.SCENE_CAMERA_KEY}"]
    assert scene.std() > 5              # the rendered scene, not a blank stand-in
