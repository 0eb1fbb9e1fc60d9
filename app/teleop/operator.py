"""What the operator's commands act on, and where the robot's W comes from.

:class:`Teleop` is the one object the page and the API command (mode, N, K_s, deadman,
e-stop, reset, home, profile switch); the checks of each command's value are the UI's.
"""

from __future__ import annotations

from dataclasses import replace
from typing import Any

import numpy as np

from app.config import AppConfig
from app.errors import EStopLatchedError, InvalidInputError, SafetyError
from app.geometry.mapper import HandMapper
from app.geometry.profile import CalibrationProfile
from app.robot import RobotConfig, Workspace, WorkspaceConfig
from app.teleop.robot_port import RobotAdapter
from app.teleop.stages import GestureAdapter


class Teleop:
    """The commands of the page and the API, over the real components.

    mapper: the calibration in use; gestures: the commander; robot: the robot side.
    """

    def __init__(self, mapper: HandMapper, gestures: GestureAdapter, robot: RobotAdapter) -> None:
        self.mapper = mapper
        self.gestures = gestures
        self.robot = robot

    def set_mode(self, mode: str) -> None:
        self.gestures.mode = mode
        self.robot.hold(f"mode changed to {mode}")

    def set_frames_to_pick(self, n: int) -> None:
        self.gestures.frames_to_pick = n

    def set_scale(self, k_s: float) -> None:
        self.mapper.update_workspace_map(scale=k_s)

    def set_enabled(self, enabled: bool) -> None:
        """The deadman; Enable is refused while the e-stop is latched."""
        if enabled and self.robot.controller.estop_latch.engaged:
            raise EStopLatchedError("the e-stop is latched: reset it first, then enable")
        if enabled and not self.robot.enabled:
            self.gestures.reset()                    # a fresh arming gesture is needed
        self.robot.set_enabled(enabled)

    def estop(self, by: str = "an operator") -> None:
        """Latch the e-stop, drop the deadman and forget the gestures' picks; ``by`` names
        who pressed it ("viewer #3"), which the page shows."""
        self.robot.controller.estop(f"e-stop pressed by {by}")
        self.robot.set_enabled(False)
        self.gestures.reset()

    def reset(self) -> None:
        """Release the e-stop; the robot holds until Enable and a fresh arming gesture."""
        self.robot.set_enabled(False)
        self.gestures.reset()
        self.robot.controller.reset()

    def home(self) -> None:
        try:
            self.robot.controller.go_home()
        except SafetyError as exc:
            raise InvalidInputError(str(exc)) from None

    def settings(self) -> dict[str, Any]:
        return {"mode": self.gestures.mode, "frames_to_pick": self.gestures.frames_to_pick,
                "scale": self.mapper.workspace_map.scale, "enabled": self.robot.enabled,
                "estop": self.robot.controller.estop_latch.engaged}

    def switch_profile(self, profile: CalibrationProfile, robot: RobotConfig) -> None:
        """Use ``profile`` from the next frame on (the wizard's save): the robot holds, the
        safety stage clips to the new W, the mapping uses the new chain."""
        self.robot.hold("calibration profile switched")
        self.robot.controller.set_workspace(Workspace(workspace_for(robot, profile)))
        self.mapper.profile = profile


def workspace_for(robot: RobotConfig, profile: CalibrationProfile) -> WorkspaceConfig:
    """The robot's W placed where the profile's W → R fit puts it (same size and limits);
    the description's own W when the fit is not rigid (a similarity fit with scale)."""
    T = np.asarray(profile.robot.T_robot_workspace, dtype=float)
    ws = robot.workspace
    if abs(np.linalg.det(T[:3, :3]) - 1.0) > 1e-6:
        return ws
    return replace(ws, T_robot_workspace=tuple(tuple(float(v) for v in row) for row in T))


def robot_config_for(config: AppConfig, profile: CalibrationProfile) -> RobotConfig:
    """The robot description ``config.robot`` with W from ``profile``."""
    robot = RobotConfig.named(config.robot)
    return robot.with_workspace(workspace_for(robot, profile))
