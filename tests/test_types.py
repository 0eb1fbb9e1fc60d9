"""The type checker finds no error in app/ (mypy, configured in pyproject.toml)."""

import pytest
from conftest import IN_CI, MYPY_RUN
from typecheck import start_mypy


@pytest.mark.slow
def test_mypy_finds_no_error_in_app(request):
    run = request.config.stash.get(MYPY_RUN, None) or start_mypy(IN_CI)
    try:
        stdout, stderr = run.communicate(timeout=280)
    finally:
        run.kill()
    assert run.returncode == 0, f"mypy found errors:\n{stdout}{stderr}"
    assert "Success: no issues found" in stdout
