"""The type checker finds no error in app/ (mypy, configured in pyproject.toml)."""

from pathlib import Path

import pytest
from conftest import IN_CI, MYPY_RUN
from typecheck import VERDICT_TIMEOUT_S, WORKER_INPUT_KEY, collect_from, start_mypy


@pytest.mark.slow
def test_mypy_finds_no_error_in_app(request):
    folder = getattr(request.config, "workerinput", {}).get(WORKER_INPUT_KEY)
    if folder and (Path(folder) / "stdout.txt").is_file():  # the xdist controller's check
        returncode, stdout, stderr = collect_from(Path(folder))
    else:
        run = request.config.stash.get(MYPY_RUN, None) or start_mypy(IN_CI)
        try:
            stdout, stderr = run.communicate(timeout=VERDICT_TIMEOUT_S)
        finally:
            run.kill()
        returncode = run.returncode
    assert returncode == 0, f"mypy found errors:\n{stdout}{stderr}"
    assert "Success: no issues found" in stdout
