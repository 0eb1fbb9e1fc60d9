"""A side environment holding LeRobot's own dataset reader, built once and cached.

``lerobot-dataset`` pins numpy, opencv, av and datasets below the project's own and needs
torchvision and torchcodec, so it lives in its own venv under the user cache
(``<cache>/handsfree/lerobot-env/<python>-<sha256 of lerobot_requirements.txt>``). The
first use builds it with pip (about 2 GB, minutes); later uses find its ``complete``
marker. A build interrupted half-way has no marker and is built again; two test runs at
once wait for each other (``flock``).

(A plain module, not a conftest: this folder is no package.)
"""

from __future__ import annotations

import fcntl
import hashlib
import shutil
import subprocess
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
REQUIREMENTS = HERE / "lerobot_requirements.txt"
PROBE = HERE / "lerobot_probe.py"
BUILD_TIMEOUT_S = 1500


class SideEnvError(RuntimeError):
    """The side environment could not be built (pip's own words included)."""


def env_dir() -> Path:
    """Where the side environment for these requirements and this Python lives."""
    from app.wheels import cache_root

    key = hashlib.sha256(REQUIREMENTS.read_bytes()).hexdigest()[:16]
    tag = f"py{sys.version_info.major}{sys.version_info.minor}"
    return cache_root() / "lerobot-env" / f"{tag}-{key}"


def python_of(env: Path) -> Path:
    return env / "bin" / "python"


def ensure(log=print) -> tuple[Path, float]:
    """(the side environment's python, seconds spent building it now: 0 when cached)."""
    env = env_dir()
    env.parent.mkdir(parents=True, exist_ok=True)
    with open(env.parent / f"{env.name}.lock", "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        if (env / "complete").is_file():
            return python_of(env), 0.0
        start = time.monotonic()
        log(f"building LeRobot's reader environment in {env} (once; minutes)")
        shutil.rmtree(env, ignore_errors=True)
        _run([sys.executable, "-m", "venv", str(env)], "python -m venv")
        _run([str(python_of(env)), "-m", "pip", "install", "-q", "--disable-pip-version-check",
              "-r", str(REQUIREMENTS)], f"pip install -r {REQUIREMENTS.name}")
        _run([str(python_of(env)), str(PROBE), "--import-only"], "importing LeRobotDataset")
        (env / "complete").write_text(REQUIREMENTS.read_text())
        return python_of(env), time.monotonic() - start


def _run(argv: list[str], what: str) -> None:
    try:
        done = subprocess.run(argv, capture_output=True, text=True, timeout=BUILD_TIMEOUT_S)
    except subprocess.TimeoutExpired as exc:
        raise SideEnvError(f"{what} took over {BUILD_TIMEOUT_S} s") from exc
    if done.returncode != 0:
        tail = "\n".join((done.stdout + done.stderr).strip().splitlines()[-15:])
        raise SideEnvError(f"{what} failed (exit {done.returncode}):\n{tail}")
