"""The project's contract: the command, the model files and the test data."""

from __future__ import annotations

import os
import subprocess
import sys

import pytest

from app.cli import COMMANDS, main


def test_unknown_command_lists_the_valid_ones(capsys):
    assert main(["frobnicate"]) == 2
    err = capsys.readouterr().err
    assert "frobnicate" in err
    for name in COMMANDS:
        assert name in err


def test_help_lists_commands(capsys):
    assert main(["--help"]) == 0
    out = capsys.readouterr().out
    assert "serve" in out and "calibrate" in out


def test_models_are_cached_and_verified(model_paths):
    from app.perception.weights import MODEL_FILES, sha256_of

    assert set(model_paths) == set(MODEL_FILES)
    for name, path in model_paths.items():
        assert sha256_of(path) == MODEL_FILES[name].sha256


@pytest.mark.slow
def test_offline_with_nothing_cached_gives_one_clear_error(tmp_path):
    env = dict(os.environ, HANDSFREE_CACHE_DIR=str(tmp_path), PIP_NO_INDEX="1",
               PIP_FIND_LINKS="", PIP_CONFIG_FILE=os.devnull)
    env.pop("HANDSFREE_MODEL_DIR", None)
    result = subprocess.run([sys.executable, "-m", "app.cli", "models", "fetch"],
                            env=env, capture_output=True, text=True, timeout=120)
    assert result.returncode == 1
    assert "handsfree models fetch" in result.stderr
    assert "HANDSFREE_MODEL_DIR" in result.stderr
    assert "hand_landmark_full.tflite" in result.stderr
    assert "Traceback" not in result.stderr
    assert not list(tmp_path.rglob("*.tflite"))


def test_model_dir_with_a_wrong_or_missing_file_is_refused(tmp_path, monkeypatch):
    from app.errors import ModelError
    from app.perception.weights import model_path

    (tmp_path / "hand_landmark_full.tflite").write_bytes(b"not a model")
    monkeypatch.setenv("HANDSFREE_MODEL_DIR", str(tmp_path))
    with pytest.raises(ModelError, match="sha256"):
        model_path("hand_landmark_full.tflite")
    with pytest.raises(ModelError, match="palm_detection_full.tflite"):
        model_path("palm_detection_full.tflite")
