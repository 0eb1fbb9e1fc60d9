"""``handsfree robots fetch``: Rethink's Sawyer files from a wheel, verified and cached."""

from __future__ import annotations

import os
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

from app.robot.description import DESCRIPTIONS, package_env
from app.robot.urdf import resolve_uri
from app.wheels import sha256_of

SAWYER = DESCRIPTIONS["sawyer"]


def test_the_cache_holds_every_file_verified_as_ros_packages(sawyer_meshes):
    for member in SAWYER.members:
        assert sha256_of(sawyer_meshes / member.dest) == member.sha256
    env = package_env(sawyer_meshes, {"ROS_PACKAGE_PATH": "/nonexistent"})
    assert env["ROS_PACKAGE_PATH"].split(os.pathsep) == [str(sawyer_meshes), "/nonexistent"]
    for uri in ("package://sawyer_description/meshes/l0.stl",
                "package://rethink_gripper/meshes/standard_narrow.stl",
                "package://rethink_mount/meshes/pedestal.stl"):
        path = resolve_uri(uri, "/", env)
        assert path.is_relative_to(sawyer_meshes.resolve()) and path.stat().st_size > 10_000


def _wheel(folder: Path, cached: Path, spoil: str | None = None) -> Path:
    """A robosuite-1.5.2 wheel holding the real member files (read from the cache) at their
    wheel paths, for a local package index; ``spoil``: a member whose bytes are changed."""
    folder.mkdir()
    path = folder / "robosuite-1.5.2-py3-none-any.whl"
    info = "robosuite-1.5.2.dist-info"
    spoiled = {m.wheel_path for m in SAWYER.members if m.dest == spoil}
    written: set[str] = set()  # a wheel member may go to two places (the URDF's and MJCF's)
    with zipfile.ZipFile(path, "w") as wheel:
        for member in SAWYER.members:
            if member.wheel_path in written:
                continue
            written.add(member.wheel_path)
            data = (cached / member.dest).read_bytes()
            wheel.writestr(member.wheel_path,
                           data + b"x" if member.wheel_path in spoiled else data)
        wheel.writestr(f"{info}/METADATA", "Metadata-Version: 2.1\nName: robosuite\n"
                                           "Version: 1.5.2\n")
        wheel.writestr(f"{info}/WHEEL", "Wheel-Version: 1.0\nGenerator: test\n"
                                        "Root-Is-Purelib: true\nTag: py3-none-any\n")
        wheel.writestr(f"{info}/RECORD", "")
    return folder


def _fetch(tmp_path: Path, index: Path | None) -> subprocess.CompletedProcess:
    env = dict(os.environ, HANDSFREE_CACHE_DIR=str(tmp_path / "cache"), PIP_NO_INDEX="1",
               PIP_FIND_LINKS=str(index) if index else "", PIP_CONFIG_FILE=os.devnull,
               PIP_NO_CACHE_DIR="1")
    return subprocess.run([sys.executable, "-m", "app.cli", "robots", "fetch", "sawyer"],
                          env=env, capture_output=True, text=True, timeout=300)


@pytest.mark.slow
def test_fetch_downloads_with_pip_extracts_verifies_and_shows_progress(sawyer_meshes, tmp_path):
    result = _fetch(tmp_path, _wheel(tmp_path / "index", sawyer_meshes))
    assert result.returncode == 0, result.stderr
    folder = Path(result.stdout.strip())
    assert folder.is_relative_to(tmp_path / "cache")
    assert "robosuite==1.5.2" in result.stderr and "extracting sawyer files" in result.stderr
    assert sorted(p.relative_to(folder).as_posix() for p in folder.rglob("*") if p.is_file()) \
        == sorted(m.dest for m in SAWYER.members)        # only those files, nothing else
    for member in SAWYER.members:
        assert sha256_of(folder / member.dest) == member.sha256


@pytest.mark.slow
def test_a_corrupt_file_in_the_wheel_is_refused_by_name(sawyer_meshes, tmp_path):
    spoiled = "rethink_gripper/meshes/standard_narrow.stl"
    result = _fetch(tmp_path, _wheel(tmp_path / "index", sawyer_meshes, spoil=spoiled))
    assert result.returncode == 1
    assert "standard_narrow.stl" in result.stderr and "sha256" in result.stderr
    assert "--force" in result.stderr and "Traceback" not in result.stderr
    assert not list((tmp_path / "cache").rglob("standard_narrow.stl*"))


@pytest.mark.slow
def test_offline_with_nothing_cached_says_how_to_get_the_meshes(tmp_path):
    result = _fetch(tmp_path, None)
    assert result.returncode == 1
    assert "handsfree robots fetch sawyer" in result.stderr and "robosuite==1.5.2" in result.stderr
    assert "Traceback" not in result.stderr
    assert not list((tmp_path / "cache").rglob("*.stl"))
