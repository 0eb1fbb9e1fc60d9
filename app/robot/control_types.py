"""The control loop's interface data: its settings (:class:`ControllerConfig`), what it is
doing (:class:`Mode`) and the snapshot it publishes every tick (:class:`RobotState`)."""

from __future__ import annotations

import enum
from dataclasses import dataclass, field

import numpy as np

from app.robot.bridges.base import BridgeStatus
from app.robot.ik import IKConfig
from app.robot.motion import MotionLimiterConfig
from app.robot.safety import SafetyConfig


class Mode(enum.Enum):
    """What the loop is doing."""

    IDLE = "idle"            # no target: at rest
    FOLLOW = "follow"        # following the newest Cartesian target
    HOME = "home"            # moving to the home pose
    HOLD = "hold"            # targets went stale: braking / holding
    ESTOP = "estop"          # e-stop latched: braking / holding


@dataclass(frozen=True)
class ControllerConfig:
    """Settings of :class:`RobotController`.

    rate_hz: control loop rate in [Hz] (>= 100 for Sawyer's 100 Hz command stream).
    ik_iterations_per_tick: PlaCo iterations per tick, warm-started from the last tick.
    setpoint_speed: speed in [m/s] at which the Cartesian setpoint walks the straight
        line to the target; None uses the robot's tool speed cap (250 mm/s for Sawyer).
    setpoint_lead_m: the setpoint advances only while the commanded tool is within this
        distance of it, [m], so the arm never trails a far-away IK goal (whose joint-space
        path would leave the straight line and could leave W).
    """

    rate_hz: float = 100.0
    ik_iterations_per_tick: int = 20
    setpoint_speed: float | None = None
    setpoint_lead_m: float = 0.01
    ik: IKConfig = field(default_factory=IKConfig)
    motion: MotionLimiterConfig = field(default_factory=MotionLimiterConfig)
    safety: SafetyConfig = field(default_factory=SafetyConfig)


@dataclass(frozen=True)
class RobotState:
    """One immutable snapshot of the robot, published every tick.

    t_s: time of the tick in [s] (``time.monotonic()``).
    tick: tick counter since start.
    mode: what the loop is doing.
    joint_names: the joints, in the order of the vectors below.
    q: (n,) commanded joint positions in [rad]; qd: (n,) velocities in [rad/s].
    measured_q: (n,) the bridge's measured joints in [rad], or None.
    tool_position: (3,) tool point in R at ``q``, [m].
    target: (3,) the current target in R after the safety stage, [m], or None.
    setpoint: (3,) the point on the straight line to the target that the IK solves for
        this tick, [m], or None.
    requested_target: (3,) the target as asked for, [m], or None.
    clipped: whether the safety stage clipped the target into W.
    ik_q: (n,) the IK solution being tracked, [rad], or None.
    ik_error_m: the IK solution's distance to the setpoint, [m] (nan without a target);
        large when the setpoint is out of reach.
    reached: the IK reached this tick's setpoint and the tool is within
        ``IKConfig.reached_tolerance_m`` (1 mm) of the target.
    estop: the e-stop is latched; estop_reason: why.
    watchdog_stale: targets are older than the watchdog timeout.
    command_age_s: age of the newest target in [s] (inf when none).
    at_rest: the commanded velocity is zero.
    bridge: the bridge's condition.
    error: the last error of the loop or of a refused target, or None.
    """

    t_s: float
    tick: int
    mode: Mode
    joint_names: tuple[str, ...]
    q: np.ndarray
    qd: np.ndarray
    measured_q: np.ndarray | None
    tool_position: np.ndarray
    target: np.ndarray | None
    setpoint: np.ndarray | None
    requested_target: np.ndarray | None
    clipped: bool
    ik_q: np.ndarray | None
    ik_error_m: float
    reached: bool
    estop: bool
    estop_reason: str | None
    watchdog_stale: bool
    command_age_s: float
    at_rest: bool
    bridge: BridgeStatus
    error: str | None
