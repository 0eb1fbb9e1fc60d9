"""Fixtures of the wizard tests: a real viser server, the Sawyer with PlaCo IK, a board."""

from __future__ import annotations

import numpy as np
import pytest
import viser
from conftest import free_port

from app.geometry import Board
from app.robot.config import ROBOTS_DIR, RobotConfig
from app.robot.ik import IKSolver
from app.robot.model import RobotModel
from app.robot.workspace import Workspace

BOARD = Board.charuco(7, 5, 0.04, 0.03, "DICT_5X5_100")
"""The board of these tests: 7 × 5 squares of 40 mm, 30 mm markers."""


@pytest.fixture()
def server():
    """A real viser server on a free local port."""
    srv = viser.ViserServer(host="127.0.0.1", port=free_port(), verbose=False)
    yield srv
    srv.stop()


@pytest.fixture(scope="session")
def sawyer():
    """(RobotModel, RobotConfig, Workspace) of the shipped Sawyer description."""
    config = RobotConfig.from_yaml(ROBOTS_DIR / "sawyer" / "robot.yaml")
    return RobotModel(config), config, Workspace(config.workspace)


@pytest.fixture()
def ik(sawyer):
    """A fresh PlaCo IK solver for the Sawyer."""
    return IKSolver(sawyer[0])


def rotation_angle_deg(R_a: np.ndarray, R_b: np.ndarray) -> float:
    """Angle in [deg] of the rotation between two (3, 3) rotations."""
    c = (np.trace(R_a.T @ R_b) - 1.0) / 2.0
    return float(np.degrees(np.arccos(np.clip(c, -1.0, 1.0))))
