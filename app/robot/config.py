"""Robot descriptions: ``robots/<name>/robot.yaml`` loaded into frozen dataclasses.

A robot is a URDF plus a ``robot.yaml`` beside it that names the tool frame, the home pose,
the joint velocity and acceleration limits and the default robot workspace W. Lengths in
[m], angles in [rad], velocities in [rad/s], accelerations in [rad/s^2].
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from app.errors import ConfigError, choices_message

ROBOTS_DIR = Path(__file__).resolve().parents[2] / "robots"
"""The robot descriptions shipped with the repository (``robots/<name>/robot.yaml``)."""

_ROBOT_KEYS = {"name", "urdf", "tool_frame", "joint_names", "home_q", "velocity_limits",
               "acceleration_limits", "tool_speed_limit", "workspace"}
_WORKSPACE_KEYS = {"origin_m", "x_axis", "y_axis", "size_m", "normal_range_m", "margin_m"}


def _floats(data: dict[str, Any], key: str, n: int | None, where: str) -> tuple[float, ...]:
    if key not in data:
        raise ConfigError(f"{where}: missing field {key!r}")
    try:
        values = tuple(float(v) for v in np.asarray(data[key], dtype=float).reshape(-1))
    except (TypeError, ValueError) as exc:
        raise ConfigError(f"{where}: field {key!r} must be a list of numbers ({exc})") from None
    if n is not None and len(values) != n:
        raise ConfigError(f"{where}: field {key!r} has {len(values)} values, expected {n}")
    if not all(np.isfinite(values)):
        raise ConfigError(f"{where}: field {key!r} holds a non-finite value: {values}")
    return values


@dataclass(frozen=True)
class WorkspaceConfig:
    """The robot workspace W: a rectangle on a plane, placed in the robot frame R.

    W's frame: origin at one corner of the rectangle, x_W and y_W along its edges, z_W the
    plane's normal (x_W × y_W). Points of W are (x, y, z) in [m] in that frame; the pane
    itself is z = 0.

    T_robot_workspace: (4, 4) homogeneous transform mapping W coordinates into R.
    size_m: (width along x_W, height along y_W) in [m].
    normal_range_m: (min, max) allowed z_W of a target in [m]; z_W > 0 is on the robot's
        side when z_W points towards the robot.
    margin_m: how far in [m] a target may lie outside the rectangle in x_W/y_W before
        it is clipped.
    """

    T_robot_workspace: tuple[tuple[float, ...], ...]
    size_m: tuple[float, float] = (0.45, 0.70)
    normal_range_m: tuple[float, float] = (0.0, 0.2)
    margin_m: float = 0.01

    @classmethod
    def from_dict(cls, data: object, where: str = "workspace") -> WorkspaceConfig:
        """Build from the ``workspace`` mapping of robot.yaml (see robots/sawyer/robot.yaml)."""
        if not isinstance(data, dict):
            raise ConfigError(f"{where}: expected a mapping, got {type(data).__name__}")
        unknown = sorted(set(data) - _WORKSPACE_KEYS)
        if unknown:
            raise ConfigError(f"{where}: unknown field {unknown[0]!r}; valid fields: "
                              + ", ".join(sorted(_WORKSPACE_KEYS)))
        origin = np.array(_floats(data, "origin_m", 3, where))
        x_axis = np.array(_floats(data, "x_axis", 3, where))
        y_axis = np.array(_floats(data, "y_axis", 3, where))
        nx, ny = np.linalg.norm(x_axis), np.linalg.norm(y_axis)
        if nx < 1e-9 or ny < 1e-9:
            raise ConfigError(f"{where}: x_axis and y_axis must be non-zero vectors")
        x_axis, y_axis = x_axis / nx, y_axis / ny
        if abs(float(x_axis @ y_axis)) > 1e-6:
            raise ConfigError(
                f"{where}: x_axis {x_axis.tolist()} and y_axis {y_axis.tolist()} must be orthogonal"
            )
        T = np.eye(4)
        T[:3, 0], T[:3, 1], T[:3, 2], T[:3, 3] = x_axis, y_axis, np.cross(x_axis, y_axis), origin
        size = _floats(data, "size_m", 2, where)
        if min(size) <= 0:
            raise ConfigError(f"{where}: size_m must be positive, got {size}")
        normal = (_floats(data, "normal_range_m", 2, where) if "normal_range_m" in data
                  else (0.0, 0.2))
        if normal[0] > normal[1]:
            raise ConfigError(f"{where}: normal_range_m must be (min, max), got {normal}")
        margin = float(data.get("margin_m", 0.01))
        if not np.isfinite(margin) or margin < 0:
            raise ConfigError(f"{where}: margin_m must be >= 0, got {margin}")
        return cls(
            T_robot_workspace=tuple(tuple(float(v) for v in row) for row in T),
            size_m=(size[0], size[1]),
            normal_range_m=(normal[0], normal[1]),
            margin_m=margin,
        )


@dataclass(frozen=True)
class RobotConfig:
    """A robot: its URDF, tool frame, home pose, limits and default workspace.

    name: short name ("sawyer").
    urdf_path: the URDF file.
    tool_frame: the URDF link whose origin is the controlled tool point.
    joint_names: the actuated joints in command order (7 for Sawyer).
    home_q: (n,) home joint positions in [rad], in ``joint_names`` order.
    velocity_limits: (n,) joint speed limits in [rad/s] used by IK and the motion limiter
        (may be lower than the URDF's).
    acceleration_limits: (n,) joint acceleration limits in [rad/s^2].
    tool_speed_limit: Cartesian speed cap of the tool point in [m/s].
    workspace: the default robot workspace W.
    """

    name: str
    urdf_path: Path
    tool_frame: str
    joint_names: tuple[str, ...]
    home_q: tuple[float, ...]
    velocity_limits: tuple[float, ...]
    acceleration_limits: tuple[float, ...]
    workspace: WorkspaceConfig
    tool_speed_limit: float = 0.25

    @property
    def n_joints(self) -> int:
        """Number of actuated joints."""
        return len(self.joint_names)

    @classmethod
    def from_yaml(cls, path: str | Path, urdf: str | Path | None = None) -> RobotConfig:
        """Load a robot.yaml; ``urdf`` overrides its ``urdf`` field (the ``--urdf`` option).

        Relative URDF paths in the file are relative to the file's folder.
        """
        path = Path(path)
        if not path.is_file():
            raise ConfigError(f"robot description {path} not found")
        try:
            data = yaml.safe_load(path.read_text())
        except yaml.YAMLError as exc:
            raise ConfigError(f"{path}: not valid YAML ({exc})") from None
        if not isinstance(data, dict):
            raise ConfigError(f"{path}: expected a mapping at the top level")
        where = str(path)
        unknown = sorted(set(data) - _ROBOT_KEYS)
        if unknown:
            raise ConfigError(f"{where}: unknown field {unknown[0]!r}; valid fields: "
                              + ", ".join(sorted(_ROBOT_KEYS)))
        if urdf is None:
            if "urdf" not in data:
                raise ConfigError(f"{where}: missing field 'urdf' (or pass --urdf PATH)")
            urdf_path = (path.parent / str(data["urdf"])).resolve()
        else:
            urdf_path = Path(urdf).resolve()
        if not urdf_path.is_file():
            raise ConfigError(f"{where}: URDF {urdf_path} not found")
        names = data.get("joint_names")
        if not isinstance(names, list) or not names or not all(isinstance(n, str) for n in names):
            raise ConfigError(f"{where}: joint_names must be a non-empty list of joint names")
        n = len(names)
        vel = _floats(data, "velocity_limits", n, where)
        acc = _floats(data, "acceleration_limits", n, where)
        if min(vel) <= 0 or min(acc) <= 0:
            raise ConfigError(f"{where}: velocity and acceleration limits must be positive")
        tool_speed = float(data.get("tool_speed_limit", 0.25))
        if not np.isfinite(tool_speed) or tool_speed <= 0:
            raise ConfigError(f"{where}: tool_speed_limit must be > 0 [m/s], got {tool_speed}")
        if "tool_frame" not in data:
            raise ConfigError(f"{where}: missing field 'tool_frame'")
        return cls(
            name=str(data.get("name", path.parent.name)),
            urdf_path=urdf_path,
            tool_frame=str(data["tool_frame"]),
            joint_names=tuple(names),
            home_q=_floats(data, "home_q", n, where),
            velocity_limits=vel,
            acceleration_limits=acc,
            workspace=WorkspaceConfig.from_dict(data.get("workspace"), f"{where}: workspace"),
            tool_speed_limit=tool_speed,
        )

    @classmethod
    def named(cls, name: str, robots_dir: Path = ROBOTS_DIR) -> RobotConfig:
        """The shipped robot ``robots/<name>/robot.yaml`` (``--robot NAME``)."""
        available = sorted(p.parent.name for p in robots_dir.glob("*/robot.yaml"))
        if name not in available:
            raise ConfigError(choices_message("robot", name, available))
        return cls.from_yaml(robots_dir / name / "robot.yaml")

    @classmethod
    def load(cls, robot: str | Path = "sawyer", urdf: str | Path | None = None,
             robots_dir: Path = ROBOTS_DIR) -> RobotConfig:
        """What ``--robot NAME_OR_PATH [--urdf PATH]`` asks for.

        robot: a shipped robot's name (``sawyer``), a robot.yaml, or a folder holding one.
        urdf: a URDF to use instead of the description's.
        """
        path = Path(robot)
        if path.is_dir():
            path = path / "robot.yaml"
        if path.suffix in (".yaml", ".yml") or path.is_file():
            return cls.from_yaml(path, urdf=urdf)
        config = cls.named(str(robot), robots_dir)
        return config if urdf is None else cls.from_yaml(
            robots_dir / str(robot) / "robot.yaml", urdf=urdf)

    def with_workspace(self, workspace: WorkspaceConfig) -> RobotConfig:
        """A copy with another robot workspace W (e.g. from a calibration profile)."""
        return replace(self, workspace=workspace)
