"""Fixtures of the physics tests: robosuite's MJCF from the cache and one compiled scene
on the Sawyer's default workspace W (building one loads every mesh, about 2 s)."""

from __future__ import annotations

from pathlib import Path

import pytest

from app.physics.scene import Scene, build_scene
from app.robot import RobotConfig, RobotModel, Workspace
from app.robot.mjcf_files import MJCF_DIR


@pytest.fixture(scope="session")
def mjcf_dir(sawyer_meshes: Path) -> Path:
    return sawyer_meshes / MJCF_DIR


@pytest.fixture(scope="session")
def sawyer_model() -> RobotModel:
    return RobotModel(RobotConfig.named("sawyer"))


@pytest.fixture(scope="session")
def scene(mjcf_dir: Path, sawyer_model: RobotModel) -> Scene:
    return build_scene(mjcf_dir, Workspace(sawyer_model.config.workspace))
