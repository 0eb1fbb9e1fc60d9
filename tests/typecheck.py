"""The type check of ``tests/test_types.py``, started early and in the background.

mypy over app/ takes tens of seconds of one core, most of it torch's own stubs, and
depends on nothing the other tests do. When the suite is going to run the check, the
suite-wide conftest starts it as soon as the tests are collected, at the lowest CPU
priority (``SCHED_IDLE``: it only takes a core the tests leave idle), and the test waits
for its verdict; run alone, the test starts it itself. (A plain module: see apphelpers.)
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
TEST_ID = "tests/test_types.py::test_mypy_finds_no_error_in_app"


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


def start_mypy(in_ci: bool) -> subprocess.Popen:
    """mypy over app/ (configured in pyproject.toml), running in the background."""
    return subprocess.Popen(
        [sys.executable, "-m", "mypy", "--no-sqlite-cache", "--cache-dir",
         str(mypy_cache_dir(in_ci))], cwd=REPO, stdout=subprocess.PIPE,
        stderr=subprocess.PIPE, text=True, preexec_fn=_idle_priority)
