"""The type checker finds no error in app/ (mypy, configured in pyproject.toml)."""

import subprocess
import sys
from pathlib import Path

import pytest
from conftest import IN_CI

from app.wheels import cache_root

REPO = Path(__file__).resolve().parents[1]


def mypy_cache_dir(tmp_path: Path) -> Path:
    """Where mypy keeps its incremental cache for this test.

    In CI an empty folder: everything is checked from nothing. Elsewhere the user cache,
    beside the models, shared by every checkout on the machine: most of a cold run is
    torch's own stubs, which do not change between checkouts; each cached module is
    used only while its file's content and its dependencies' interfaces are unchanged,
    and the errors of cached modules are reported again, so the verdict is the same.
    The filesystem store (``--no-sqlite-cache``) replaces each entry atomically, so
    checkouts may run the test at the same time.
    """
    return tmp_path / "mypy-cache" if IN_CI else cache_root() / "mypy-cache"


@pytest.mark.slow
def test_mypy_finds_no_error_in_app(tmp_path):
    done = subprocess.run([sys.executable, "-m", "mypy", "--no-sqlite-cache", "--cache-dir",
                           str(mypy_cache_dir(tmp_path))], cwd=REPO, capture_output=True,
                          text=True, timeout=280)
    assert done.returncode == 0, f"mypy found errors:\n{done.stdout}{done.stderr}"
    assert "Success: no issues found" in done.stdout
