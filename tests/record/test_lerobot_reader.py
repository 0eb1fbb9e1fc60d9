"""LeRobot's own ``LeRobotDataset`` (``lerobot-dataset`` 0.4.4) reads what the app records.

The reader runs in a side environment (``lerobot_env.py``, built once under the user cache)
on episodes recorded through the real app and its Python client: two episodes, then the
app restarted on the same folder and one more appended. Every frame LeRobot decodes
(torchcodec) must equal PyAV's decode of the same video at the same time, states and
actions equal what the parquet holds, a forked two-worker DataLoader returns every item,
and ``delta_timestamps`` windows hold the previous frames, padded at episode starts.
Where the side environment cannot be built (no package index) this skips; with ``CI`` set
it fails.
"""

from __future__ import annotations

import hashlib
import json
import os
import subprocess
from pathlib import Path

import numpy as np
import pytest
from conftest import free_port, missing, wait_until
from lerobot_env import BUILD_TIMEOUT_S, PROBE, SideEnvError, ensure
from readers import assert_video_matches_pyav, load_episodes, load_frames

from app.client import HandsFree

REPO_ID = "local/handsfree"
CAMERA = "observation.images.camera"
EPISODES = [("follow the demo hand", 12), ("follow it again", 9)]
APPENDED = [("after a restart", 8)]


def _record_with_app(root: Path, episodes: list[tuple[str, int]]) -> None:
    """Record ``(task, at least N frames)`` episodes through a served app (demo source)
    into ``root`` (appended to when it holds a dataset), then stop the app."""
    from app.config import AppConfig, ServerConfig, SourceConfig
    from app.ui import TeleopApp

    cfg = AppConfig(server=ServerConfig(port=free_port(), api_port=free_port(), estop_port=0),
                    source=SourceConfig(spec="demo"), dataset=root, dataset_repo_id=REPO_ID)
    app = TeleopApp(cfg)
    app.start()
    try:
        with HandsFree(app.api_url) as hf:
            hf.enable()
            for task, frames in episodes:
                with hf.record(task):
                    wait_until(lambda n=frames: hf.record_status().frames >= n, timeout_s=60,
                               what=f"{frames} frames recorded")
        assert app.episode_recorder.drain(60)
    finally:
        app.stop()


def _digest(frame: np.ndarray) -> str:
    return hashlib.sha256(np.ascontiguousarray(frame).tobytes()).hexdigest()


@pytest.mark.slow
@pytest.mark.timeout(BUILD_TIMEOUT_S + 600)
def test_lerobot_reads_the_apps_recordings(tmp_path):
    try:
        python, built_s = ensure()
    except SideEnvError as exc:
        missing(f"LeRobot's reader environment could not be built: {exc}")
    root = tmp_path / "ds"
    _record_with_app(root, EPISODES)
    _record_with_app(root, APPENDED)
    out = tmp_path / "lerobot.npz"
    env = {**os.environ, "HF_HUB_OFFLINE": "1", "HF_HOME": str(tmp_path / "hf")}
    done = subprocess.run([str(python), str(PROBE), str(root), REPO_ID, str(out)], env=env,
                          capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stderr[-3000:]
    got = np.load(out)
    meta = json.loads(Path(f"{out}.json").read_text())

    ours = load_frames(root)
    episodes = load_episodes(root)
    n = len(ours)
    tasks = [task for task, _ in EPISODES + APPENDED]
    assert meta["len"] == n and meta["num_episodes"] == 3 and meta["fps"] == 30
    assert meta["state_names"][-1] == "gripper" and len(meta["state_names"]) == 8
    np.testing.assert_array_equal(got["index"], np.arange(n))
    np.testing.assert_array_equal(got["episode_index"], ours["episode_index"])
    np.testing.assert_array_equal(got["frame_index"], ours["frame_index"])
    np.testing.assert_allclose(got["timestamp"], ours["timestamp"], atol=1e-6)
    np.testing.assert_array_equal(got["state"], np.array(ours["observation.state"], np.float32))
    np.testing.assert_array_equal(got["action"], np.array(ours["action"], np.float32))
    np.testing.assert_array_equal(got["keypoints"],
                                  np.array(ours["observation.hand.keypoints_px"], np.float32))
    assert meta["tasks"] == [tasks[e] for e in ours["episode_index"]]

    # every frame LeRobot decoded is PyAV's frame of the same video at the same time
    assert_video_matches_pyav(root, episodes, CAMERA, got["frames"], got["episode_index"],
                              got["timestamp"])

    # a forked two-worker DataLoader returns every item once, frames intact
    item_hash = [_digest(f) for f in got["frames"]]
    assert sorted(meta["loader_index"]) == list(range(n))
    assert meta["loader_sha256"] == [item_hash[i] for i in meta["loader_index"]]

    # delta_timestamps: the previous frame and the two previous states, clamped to the
    # episode's first frame and flagged as padding there
    first = {ep: int(np.flatnonzero(got["episode_index"] == ep)[0]) for ep in range(3)}
    for i in range(n):
        start = first[int(got["episode_index"][i])]
        back = [max(i - k, start) for k in (1, 0)]
        assert meta["window_sha256"][i] == [item_hash[j] for j in back], f"item {i}"
        np.testing.assert_array_equal(got["window_camera_pad"][i], [i - 1 < start, False])
        states = [max(i - k, start) for k in (2, 1, 0)]
        np.testing.assert_array_equal(got["window_state"][i], got["state"][states])
        np.testing.assert_array_equal(got["window_state_pad"][i],
                                      [i - 2 < start, i - 1 < start, False])
    print(f"LeRobot reader environment: {'built in %.0f s' % built_s if built_s else 'cached'}")
