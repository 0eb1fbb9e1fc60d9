"""Episodes recorded through the real app (demo source, sim robot, HTTP API), read back
with the independent readers; a SIGKILL mid-episode loses only that episode, a Ctrl-C
saves it."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import urllib.error
import urllib.request
from pathlib import Path

import numpy as np
import pytest
from conftest import ctrl_c_reaches_it, free_port, wait_until
from readers import decode_at, info, load_episodes, load_frames, load_tasks, psnr_db

REPO = Path(__file__).resolve().parents[2]


def _http(method: str, url: str, body=None, token=None, headers=None):
    req = urllib.request.Request(url, data=None if body is None else json.dumps(body).encode(),
                                 method=method)
    if body is not None:
        req.add_header("Content-Type", "application/json")
    for name, value in (headers or {}).items():
        req.add_header(name, value)
    if token:
        req.add_header("Authorization", f"Bearer {token}")
    try:
        with urllib.request.urlopen(req, timeout=10) as resp:
            return resp.status, json.loads(resp.read() or b"{}")
    except urllib.error.HTTPError as exc:
        return exc.code, json.loads(exc.read() or b"{}")


def _wait(cond, timeout=20.0):
    wait_until(cond, timeout)


def _episode(api, token, task, frames):
    status, body = _http("POST", f"{api}/api/record", {"action": "start", "task": task}, token)
    assert status == 200 and body["recording"], body
    # read with the token, which renews the control lease as a client's requests do
    _wait(lambda: _http("GET", f"{api}/api/record", token=token)[1]["frames"] >= frames)


@pytest.mark.slow
def test_demo_episodes_through_the_app_read_back(tmp_path):
    from app.config import AppConfig, ServerConfig, SourceConfig
    from app.ui import TeleopApp

    root = tmp_path / "ds"
    cfg = AppConfig(server=ServerConfig(port=free_port(), api_port=free_port(), estop_port=0),
                    source=SourceConfig(spec="demo"), dataset=root, dataset_repo_id="me/demo")
    app = TeleopApp(cfg)
    seen: dict[int, tuple[np.ndarray, np.ndarray]] = {}
    app.pipeline.add_listener(lambda s: s.frame is not None and seen.setdefault(
        s.frame.index, (s.frame.image_bgr, np.asarray(s.robot.q, np.float32))))
    app.start()
    try:
        api = app.api_url
        # a viewer without the token may look but not record
        assert _http("POST", f"{api}/api/record", {"action": "start", "task": "x"})[0] == 403
        token = _http("POST", f"{api}/api/control")[1]["token"]
        assert _http("POST", f"{api}/api/record", {"action": "start"}, token)[0] == 400
        assert _http("POST", f"{api}/api/record", {"action": "jump"}, token)[0] == 400
        # the control gate's rules hold here too: JSON only, same-origin, well-formed tokens
        start = {"action": "start", "task": "x"}
        assert _http("POST", f"{api}/api/record", start, token,
                     {"Content-Type": "text/plain"})[0] == 415
        assert _http("POST", f"{api}/api/record", start, token,
                     {"Origin": "http://evil.example"})[0] == 403
        assert _http("POST", f"{api}/api/record", start, "tok en")[0] == 403
        assert not app.episode_recorder.status.recording
        # the app starts with Enable off: the controller enables, then the demo drives the arm
        assert _http("POST", f"{api}/api/command", {"enable": True}, token)[0] == 200
        _wait(lambda: not app.pipeline.snapshot().robot.holding)
        _episode(api, token, "follow the demo hand", 20)
        assert _http("POST", f"{api}/api/record", {"action": "stop"}, token)[1]["saved"] == 1
        _episode(api, token, "a take to throw away", 10)
        assert _http("POST", f"{api}/api/record", {"action": "discard"}, token)[0] == 200
        _episode(api, token, "follow it again", 15)
        _http("POST", f"{api}/api/record", {"action": "stop"}, token)
        assert app.episode_recorder.drain(30)
        status = _http("GET", f"{api}/api/record")[1]
        assert status["saved"] == 2 and status["discarded"] == 1 and status["dropped"] == 0
    finally:
        app.stop()

    from app.record.inspect import check

    assert check(root) == []
    meta = info(root)
    assert meta["total_episodes"] == 2 and meta["fps"] == 30
    assert meta["handsfree"]["repo_id"] == "me/demo"
    assert sorted(load_tasks(root).index) == ["follow it again", "follow the demo hand"]
    frames = load_frames(root)
    episodes = load_episodes(root)
    assert list(episodes["length"]) == [frames["episode_index"].count(0),
                                        frames["episode_index"].count(1)]
    assert all(n >= 15 for n in episodes["length"])
    assert frames["index"] == list(range(len(frames)))
    moved = []
    for ep in (0, 1):
        rows = frames.filter(lambda r, ep=ep: r["episode_index"] == ep)
        ts = np.array(rows["timestamp"])
        assert np.all(np.diff(ts) > 0)
        sources = rows["observation.source_frame_index"]
        assert np.all(np.diff(sources) > 0)  # every frame once, in order
        action = np.array(rows["action"], np.float32)
        assert action.shape == (len(rows), 8)
        np.testing.assert_allclose(action[:, :7], [seen[i][1] for i in sources], atol=1e-6)
        moved.append(np.ptp(action[:, :7], axis=0).max())
        video = root / f"videos/observation.images.camera/chunk-000/file-{ep:03d}.mp4"
        decoded = decode_at(video, list(ts))
        assert min(psnr_db(d, seen[i][0]) for d, i in zip(decoded, sources)) > 30.0
    assert max(moved) > 1e-4  # the demo hand moved the arm while we recorded


@pytest.mark.slow
def test_sigkill_mid_episode_keeps_the_saved_episodes(tmp_path):
    root, proc, api, token = _serve_demo(tmp_path / "ds")
    try:
        _episode(api, token, "kept", 10)
        _http("POST", f"{api}/api/record", {"action": "stop"}, token)
        _wait(lambda: _http("GET", f"{api}/api/record", token=token)[0] == 200  # the lease
              and (root / "meta" / "info.json").is_file() and info(root)["total_episodes"] == 1)
        _episode(api, token, "killed", 20)
        assert (root / ".staging" / "video.mp4").is_file()
    finally:
        proc.send_signal(signal.SIGKILL)
        proc.wait(10)
    assert info(root)["total_episodes"] == 1
    frames = load_frames(root)
    assert set(frames["episode_index"]) == {0} and len(frames) == info(root)["total_frames"]
    assert list(load_tasks(root).index) == ["kept"]
    from app.record import LeRobotWriter
    from app.record.inspect import check, staging_note

    assert check(root) == [] and "cut short" in staging_note(root)
    writer = LeRobotWriter(root)  # the next session cleans up and appends after episode 0
    assert not (root / ".staging").exists() and writer.total_episodes == 1


@pytest.mark.slow
def test_ctrl_c_mid_episode_saves_the_open_episode(tmp_path):
    """A clean stop loses nothing: Ctrl-C while an episode is being recorded saves it."""
    root, proc, api, token = _serve_demo(tmp_path / "ds")
    try:
        _episode(api, token, "open at Ctrl-C", 15)
        proc.send_signal(signal.SIGINT)
        assert proc.wait(60) == 0, _said(root)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait(10)
    assert info(root)["total_episodes"] == 1
    frames = load_frames(root)
    assert len(frames) == info(root)["total_frames"] >= 15
    assert list(load_episodes(root)["length"]) == [len(frames)]
    assert list(load_tasks(root).index) == ["open at Ctrl-C"]
    video = root / "videos/observation.images.camera/chunk-000/file-000.mp4"
    assert len(decode_at(video, list(frames["timestamp"]))) == len(frames)
    from app.record.inspect import check

    assert check(root) == [] and not (root / ".staging").exists()


def _serve_demo(root: Path):
    """``handsfree serve --source demo --dataset root`` in a child process, once its API
    answers; returns the dataset folder, the process, the API's URL and a control token."""
    port, api_port, estop_port = free_port(), free_port(), free_port()
    env = {**os.environ, "PYTHONPATH": str(REPO)}
    with open(_stderr_file(root), "wb") as err:  # a file: a full pipe would block the child
        proc = subprocess.Popen(
            [sys.executable, "-m", "app.cli", "serve", "--source", "demo", "--host",
             "127.0.0.1", "--port", str(port), "--api-port", str(api_port), "--estop-port",
             str(estop_port), "--dataset", str(root),
             "--bridge", "sim"],  # the kinematic arm: these tests are about the recording
            cwd=REPO, env=env, stdout=subprocess.DEVNULL, stderr=err,
            preexec_fn=ctrl_c_reaches_it)
    api = f"http://127.0.0.1:{api_port}"

    def up() -> bool:
        assert proc.poll() is None, f"serve exited ({proc.returncode}) unasked:\n{_said(root)}"
        return _reachable(api)
    try:
        _wait(up, timeout=90)
        token = _http("POST", f"{api}/api/control")[1]["token"]
    except (AssertionError, OSError, KeyError):
        proc.kill()
        proc.wait(10)
        raise
    return root, proc, api, token


def _stderr_file(root: Path) -> Path:
    return root.parent / f"{root.name}.serve-stderr.txt"


def _said(root: Path) -> str:
    """What the child of ``_serve_demo(root)`` wrote to stderr so far."""
    return _stderr_file(root).read_text(errors="replace")


def _reachable(api: str) -> bool:
    try:
        return _http("GET", f"{api}/api/health")[0] == 200
    except OSError:
        return False
