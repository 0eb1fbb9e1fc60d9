"""``handsfree serve`` recording options reach the app's settings; bad ones stop it early."""

from __future__ import annotations

from pathlib import Path

import pytest

from app.errors import ConfigError
from app.ui.serve import build_parser, config_from_args


def test_recording_options(tmp_path):
    args = build_parser().parse_args(
        ["--source", "demo", "--dataset", str(tmp_path / "ds"), "--dataset-repo-id", "me/x",
         "--mcap", str(tmp_path / "s.mcap"), "--split-on-fist", "--max-episode-s", "20"])
    cfg = config_from_args(args)
    assert cfg.dataset == tmp_path / "ds" and cfg.dataset_repo_id == "me/x"
    assert cfg.mcap == tmp_path / "s.mcap"
    assert cfg.record_split_on_fist and cfg.record_max_episode_s == 20.0
    plain = config_from_args(build_parser().parse_args(["--source", "demo"]))
    assert plain.dataset is None and plain.mcap is None and not plain.record_split_on_fist


def test_a_folder_that_is_no_dataset_is_refused_before_anything_starts(tmp_path):
    from conftest import free_port

    from app.config import AppConfig, ServerConfig, SourceConfig
    from app.ui import TeleopApp

    folder = tmp_path / "mine"
    folder.mkdir()
    (folder / "notes.txt").write_text("keep me")
    app = TeleopApp(AppConfig(server=ServerConfig(port=free_port(), api_port=free_port(), estop_port=0),
                              source=SourceConfig(spec="demo"), dataset=folder))
    with pytest.raises(ConfigError, match="not empty"):
        app.start()
    assert not app.controller.running
    assert not app.pipeline.running
    assert Path(folder / "notes.txt").read_text() == "keep me"
