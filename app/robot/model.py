"""The robot's kinematic model from its URDF: joint names and limits, FK via yourdfpy.

yourdfpy's forward kinematics is the independent reference the PlaCo IK is checked
against; the UI uses :meth:`RobotModel.load_display_urdf` to draw the robot.
"""

from __future__ import annotations

import re
import threading
import xml.etree.ElementTree as ET
from functools import cached_property

import numpy as np
import yourdfpy

from app.errors import ConfigError, InvalidInputError, choices_message
from app.robot.config import RobotConfig
from app.robot.urdf import filename_handler


class RobotModel:
    """Joint names, limits and forward kinematics of one robot.

    config: the robot description; its ``joint_names`` must be actuated joints of the
        URDF and ``tool_frame`` one of its links; ``home_q`` must lie within the limits.
    """

    def __init__(self, config: RobotConfig) -> None:
        self.config = config
        try:
            root = ET.parse(config.urdf_path).getroot()
        except (ET.ParseError, OSError) as exc:
            raise ConfigError(f"cannot read URDF {config.urdf_path}: {exc}") from None
        if root.tag != "robot":
            raise ConfigError(f"{config.urdf_path} is not a URDF (root element <{root.tag}>, "
                              "expected <robot>)")
        try:
            self.urdf = yourdfpy.URDF.load(
                str(config.urdf_path), load_meshes=False, build_collision_scene_graph=False,
                load_collision_meshes=False,
                filename_handler=filename_handler(config.urdf_path),
            )
        except (ET.ParseError, ValueError, OSError) as exc:
            raise ConfigError(f"cannot read URDF {config.urdf_path}: {exc}") from None
        actuated = list(self.urdf.actuated_joint_names)
        for name in config.joint_names:
            if name not in actuated:
                raise ConfigError(choices_message("joint", name, actuated))
        if config.tool_frame not in self.urdf.link_map:
            raise ConfigError(choices_message("tool frame", config.tool_frame, self.urdf.link_map))
        lower, upper = [], []
        for name in config.joint_names:
            limit = self.urdf.joint_map[name].limit
            if limit is None or limit.lower is None or limit.upper is None:
                raise ConfigError(f"joint {name!r} of {config.urdf_path} has no position limits")
            lower.append(limit.lower)
            upper.append(limit.upper)
        self.lower = np.array(lower, dtype=np.float64)
        """(n,): lower joint limits in [rad]."""
        self.upper = np.array(upper, dtype=np.float64)
        """(n,): upper joint limits in [rad]."""
        self.home_q = np.array(config.home_q, dtype=np.float64)
        """(n,): the home pose in [rad]."""
        if np.any(self.home_q < self.lower) or np.any(self.home_q > self.upper):
            raise ConfigError(f"home_q {self.home_q.tolist()} lies outside the joint limits")
        self._actuated = actuated
        self._fk_lock = threading.Lock()

    @property
    def joint_names(self) -> tuple[str, ...]:
        """The controlled joints, in command order."""
        return self.config.joint_names

    @property
    def n_joints(self) -> int:
        """Number of controlled joints."""
        return len(self.config.joint_names)

    @property
    def base_frame(self) -> str:
        """The URDF's root link: the robot frame R."""
        return self.urdf.base_link

    def check_q(self, q: np.ndarray, what: str = "q") -> np.ndarray:
        """Validate a joint vector: (n,) finite, in [rad]. Returns it as float64."""
        arr = np.asarray(q, dtype=np.float64)
        if arr.shape != (self.n_joints,):
            raise InvalidInputError(f"{what} must have shape ({self.n_joints},), got {arr.shape}")
        if not np.all(np.isfinite(arr)):
            raise InvalidInputError(f"{what} holds a non-finite value: {arr.tolist()}")
        return arr

    def within_limits(self, q: np.ndarray, tol: float = 1e-9) -> bool:
        """Whether q (n,) in [rad] lies within the joint limits (plus ``tol`` [rad])."""
        q = self.check_q(q)
        return bool(np.all(q >= self.lower - tol) and np.all(q <= self.upper + tol))

    def fk(self, q: np.ndarray, frame: str | None = None) -> np.ndarray:
        """T_robot_frame (4, 4) by yourdfpy for joint positions q (n,) in [rad].

        frame: a link name, the tool frame by default. Joints not in ``joint_names`` are 0.
        Thread-safe.
        """
        q = self.check_q(q)
        cfg = dict.fromkeys(self._actuated, 0.0)
        cfg.update(zip(self.joint_names, q.tolist()))
        with self._fk_lock:
            self.urdf.update_cfg(cfg)
            return np.array(self.urdf.get_transform(frame or self.config.tool_frame,
                                                    self.base_frame))

    def tool_position(self, q: np.ndarray) -> np.ndarray:
        """(3,): tool point in R, [m], by yourdfpy FK."""
        return self.fk(q)[:3, 3]

    @cached_property
    def kinematics_urdf(self) -> str:
        """The URDF text without visual and collision elements (what the IK loads)."""
        text = self.config.urdf_path.read_text()
        text = re.sub(r"<visual\b.*?</visual>", "", text, flags=re.S)
        return re.sub(r"<collision\b.*?</collision>", "", text, flags=re.S)

    def load_display_urdf(self) -> yourdfpy.URDF:
        """A yourdfpy URDF with its meshes loaded (package:// and relative paths resolved)."""
        return yourdfpy.URDF.load(
            str(self.config.urdf_path), load_meshes=True, build_collision_scene_graph=False,
            load_collision_meshes=False, filename_handler=filename_handler(self.config.urdf_path),
        )
