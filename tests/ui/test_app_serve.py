"""``handsfree serve`` as a user starts it: prints the URLs, stops cleanly on Ctrl-C."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time

import pytest
from apphelpers import http
from conftest import REPO_ROOT, ctrl_c_reaches_it, free_port, wait_until


@pytest.mark.slow
def test_serve_prints_the_url_serves_and_stops_on_ctrl_c(tmp_path) -> None:
    port, api_port, estop_port = free_port(), free_port(), free_port()
    record = tmp_path / "session"
    proc = subprocess.Popen(
        [sys.executable, "-m", "app.cli", "--port", str(port), "--api-port", str(api_port),
         "--estop-port", str(estop_port), "--source", "demo", "--record", str(record)],
        cwd=REPO_ROOT, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
        env={**os.environ, "PYTHONUNBUFFERED": "1"}, preexec_fn=ctrl_c_reaches_it)
    try:
        lines = []
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline:
            line = proc.stdout.readline()
            lines.append(line)
            if "Press Ctrl-C" in line:
                break
        out = "".join(lines)
        assert f"http://127.0.0.1:{port}" in out and "demo source" in out
        status, health = http("GET", f"http://127.0.0.1:{api_port}/api/health")
        assert status == 200 and health["worker_running"]
        index = record / "frames.jsonl"            # recording, frame by frame, meanwhile
        wait_until(lambda: index.is_file() and len(index.read_text().splitlines()) >= 5,
                   20.0, "5 recorded frames")
        proc.send_signal(signal.SIGINT)
        assert proc.wait(timeout=20) == 0
        # the session was recorded, frame by frame, with what the app made of each
        frames = (record / "frames.jsonl").read_text().splitlines()
        states = (record / "state.jsonl").read_text().splitlines()
        assert len(frames) >= 5 and len(states) == len(frames)
        assert (record / json.loads(frames[0])["file"]).is_file()
    finally:
        if proc.poll() is None:
            proc.kill()


@pytest.mark.slow
def test_a_bad_source_is_refused_with_the_valid_forms() -> None:
    result = subprocess.run([sys.executable, "-m", "app.cli", "serve", "--source", "webcam"],
                            cwd=REPO_ROOT, capture_output=True, text=True, timeout=60)
    assert result.returncode == 1
    assert "invalid source 'webcam'" in result.stderr and "camera:N" in result.stderr
