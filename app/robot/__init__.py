"""app.robot: the robot side of Hands-Free.

URDF model and robot descriptions, PlaCo IK, the motion limiter, the safety stage, the
fixed-rate control loop and the bridges to a simulated or a real (ROS) robot. Import from
here; the modules behind are private to the package.
"""

from __future__ import annotations

from app.robot.config import ROBOTS_DIR, RobotConfig, WorkspaceConfig
from app.robot.control_types import ControllerConfig, Mode, RobotState
from app.robot.controller import RobotController
from app.robot.ik import IKConfig, IKResult, IKSolver
from app.robot.model import RobotModel
from app.robot.motion import JointLimits, MotionLimiter, MotionLimiterConfig
from app.robot.safety import EStop, SafeTarget, SafetyConfig, SafetyStage, Watchdog
from app.robot.urdf import filename_handler, find_package, resolve_uri
from app.robot.workspace import Workspace

__all__ = [
    "ROBOTS_DIR", "RobotConfig", "WorkspaceConfig", "ControllerConfig", "Mode",
    "RobotController", "RobotState", "IKConfig", "IKResult", "IKSolver", "RobotModel",
    "JointLimits", "MotionLimiter", "MotionLimiterConfig", "EStop", "SafetyConfig", "SafetyStage",
    "SafeTarget", "Watchdog", "filename_handler", "find_package", "resolve_uri", "Workspace",
]
