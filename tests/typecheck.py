"""The type check of ``tests/test_types.py``, started early and in the background.

mypy over app/ takes tens of seconds of one core, most of it torch's own stubs, and
depends on nothing the other tests do. When the suite is going to run the check, the
suite-wide conftest starts it as soon as the tests are collected, at the lowest CPU
priority (``SCHED_IDLE``: it only takes a core the tests leave idle), and the test waits
for its verdict; run alone, the test starts it itself. Under pytest-xdist every worker
collects every test, so there the controller starts the one check (``start_mypy_into``) once
a worker's collection holds the test, and the test, in whichever worker runs it, reads the
verdict from the folder it writes (``collect_from``). (A plain module: see apphelpers.)
"""

from __future__ import annotations

import os
import subprocess
import sys
import threading
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
TEST_ID = "tests/test_types.py::test_mypy_finds_no_error_in_app"
VERDICT_TIMEOUT_S = 280.0
"""How long the test waits for mypy's verdict [s]."""
WORKER_INPUT_KEY = "handsfree_mypy_dir"
"""The key of ``workerinput`` (pytest-xdist) naming the folder of the controller's check."""


def mypy_cache_dir(in_ci: bool) -> Path:
    """Where mypy keeps its incremental cache.

    In CI none (mypy's ``/dev/null``: read nothing, write nothing), so everything is
    checked from nothing. Elsewhere the user cache,
    beside the models, shared by every checkout on the machine: most of a cold run is
    torch's own stubs, which do not change between checkouts; each cached module is
    used only while its file's content and its dependencies' interfaces are unchanged,
    and the errors of cached modules are reported again, so the verdict is the same.
    The filesystem store (``--no-sqlite-cache``) replaces each entry atomically, so
    checkouts may run the check at the same time.
    """
    if in_ci:
        return Path(os.devnull)
    from app.wheels import cache_root

    return cache_root() / "mypy-cache"


def _idle_priority() -> None:
    """In the child: run only on a core nothing else wants (else at nice 19)."""
    try:
        os.sched_setscheduler(0, os.SCHED_IDLE, os.sched_param(0))
    except (AttributeError, OSError):
        os.nice(19)


def _mypy_argv(in_ci: bool) -> list[str]:
    return [sys.executable, "-m", "mypy", "--no-sqlite-cache", "--cache-dir",
            str(mypy_cache_dir(in_ci))]


def start_mypy(in_ci: bool) -> subprocess.Popen:
    """mypy over app/ (configured in pyproject.toml), running in the background."""
    return subprocess.Popen(_mypy_argv(in_ci), cwd=REPO, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, preexec_fn=_idle_priority)


def start_mypy_into(folder: Path, in_ci: bool) -> subprocess.Popen:
    """mypy as :func:`start_mypy`, its output into ``folder``'s ``stdout.txt`` and
    ``stderr.txt`` and, once it exits, its exit status into ``returncode`` (written whole,
    by a rename), for :func:`collect_from` in another process."""
    with open(folder / "stdout.txt", "w") as out, open(folder / "stderr.txt", "w") as err:
        run = subprocess.Popen(_mypy_argv(in_ci), cwd=REPO, stdout=out, stderr=err,
                               preexec_fn=_idle_priority)

    def record_exit() -> None:
        partial = folder / "returncode.partial"
        partial.write_text(str(run.wait()))
        partial.replace(folder / "returncode")
    threading.Thread(target=record_exit, name="mypy-verdict", daemon=True).start()
    return run


def collect_from(folder: Path, timeout_s: float = VERDICT_TIMEOUT_S) -> tuple[int, str, str]:
    """(exit status, stdout, stderr) of the check :func:`start_mypy_into` runs into
    ``folder``, once it has exited; AssertionError after ``timeout_s`` [s]."""
    deadline = time.monotonic() + timeout_s
    while not (folder / "returncode").is_file():
        if time.monotonic() > deadline:
            raise AssertionError(f"mypy gave no verdict within {timeout_s} s")
        time.sleep(0.2)
    return (int((folder / "returncode").read_text()), (folder / "stdout.txt").read_text(),
            (folder / "stderr.txt").read_text())
