"""``handsfree dataset info|check DIR`` on a recorded dataset, intact and damaged."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest
from test_lerobot_writer import _images, _record

from app.record import LeRobotWriter

REPO = Path(__file__).resolve().parents[2]


def _run(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "app.cli", "dataset", *args], cwd=REPO,
                          env={**os.environ, "PYTHONPATH": str(REPO)}, capture_output=True,
                          text=True, timeout=120)


@pytest.mark.slow
def test_info_and_check_of_a_good_and_a_damaged_dataset(tmp_path, testdata):
    root = tmp_path / "ds"
    images = _images(testdata, 9)
    writer = LeRobotWriter(root, fps=30, repo_id="me/cubes")
    _record(writer, images[:5], "pick the cube")
    _record(writer, images[5:], "pick the cube")

    out = _run("info", str(root))
    assert out.returncode == 0, out.stderr
    assert "episodes  2" in out.stdout and "frames    9" in out.stdout
    assert "0.3 s at 30 fps" in out.stdout and "me/cubes" in out.stdout
    assert "observation.state" in out.stdout and "[8]" in out.stdout
    assert "0: pick the cube" in out.stdout

    ok = _run("check", str(root))
    assert ok.returncode == 0 and "consistent" in ok.stdout, ok.stdout

    (root / "videos/observation.images.camera/chunk-000/file-001.mp4").unlink()
    info_path = root / "meta/info.json"
    info = json.loads(info_path.read_text())
    info["total_frames"] = 10
    info_path.write_text(json.dumps(info))
    bad = _run("check", str(root))
    assert bad.returncode == 1
    assert "episode 1: video videos/observation.images.camera/chunk-000/file-001.mp4 is " \
           "missing" in bad.stdout
    assert "episodes cover 9 frames, info.json says 10" in bad.stdout

    missing = _run("info", str(tmp_path / "nothing"))
    assert missing.returncode == 1 and "info.json is missing" in missing.stderr
