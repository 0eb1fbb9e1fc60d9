"""The motion limiter: joint commands at a fixed rate within speed and acceleration limits.

Each tick moves every joint toward its goal at the largest speed from which it can still
stop at the goal with its acceleration limit, never faster than its velocity limit, and
changes each joint's speed by at most ``acceleration_limit * dt`` per tick. The joint
velocities are then scaled together so the tool point's Cartesian speed stays under the
cap. With no goal it brakes every joint at its acceleration limit to rest (smooth stop).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from app.errors import InvalidInputError
from app.types import readonly_copy


@dataclass(frozen=True)
class MotionLimiterConfig:
    """Settings of :class:`MotionLimiter`.

    velocity_scale: fraction in (0, 1] of the robot's joint velocity limits to use.
    tool_speed_limit: Cartesian speed cap of the tool point in [m/s]; None uses the
        robot.yaml value (250 mm/s for Sawyer).
    """

    velocity_scale: float = 1.0
    tool_speed_limit: float | None = None


@dataclass(frozen=True, eq=False)
class JointLimits:
    """A robot's joint limits, each (n,) float64, read-only.

    velocity: speed limits in [rad/s], > 0.
    acceleration: acceleration limits in [rad/s^2], > 0.
    lower, upper: position limits in [rad].
    """

    velocity: np.ndarray
    acceleration: np.ndarray
    lower: np.ndarray
    upper: np.ndarray

    def __post_init__(self) -> None:
        n = np.shape(self.velocity)[0] if np.ndim(self.velocity) == 1 else -1
        for name in ("velocity", "acceleration", "lower", "upper"):
            arr = np.asarray(getattr(self, name), dtype=np.float64)
            if arr.shape != (n,):
                raise InvalidInputError(f"joint limits: {name} must have the velocity "
                                        f"limits' shape ({n},), got {arr.shape}")
            object.__setattr__(self, name, readonly_copy(arr))
        if not (np.all(self.velocity > 0) and np.all(self.acceleration > 0)):
            raise InvalidInputError("velocity and acceleration limits must be positive")


class MotionLimiter:
    """Joint position commands that respect velocity, acceleration and tool-speed limits.

    limits: the joint limits; goals are clipped into lower..upper.
    tool_jacobian: q (n,) -> (3, n) tool-point Jacobian in [m/rad] in R, for the cap.
    tool_speed_limit: cap in [m/s] of |J(q) qd|.
    dt_s: control period in [s].
    """

    def __init__(self, limits: JointLimits,
                 tool_jacobian: Callable[[np.ndarray], np.ndarray] | None = None,
                 tool_speed_limit: float | None = None, dt_s: float = 0.01) -> None:
        self.limits = limits
        self.velocity_limits = limits.velocity
        self.acceleration_limits = limits.acceleration
        n = self.velocity_limits.shape[0]
        if dt_s <= 0:
            raise InvalidInputError(f"dt_s must be > 0 [s], got {dt_s}")
        if tool_speed_limit is not None and tool_speed_limit <= 0:
            raise InvalidInputError(f"tool_speed_limit must be > 0 [m/s], got {tool_speed_limit}")
        self.lower = limits.lower
        self.upper = limits.upper
        self.tool_jacobian = tool_jacobian
        self.tool_speed_limit = tool_speed_limit
        self.dt_s = float(dt_s)
        self._dv = self.acceleration_limits * self.dt_s
        """(n,): the largest speed change of one tick, [rad/s]."""
        self._q = np.clip(np.zeros(n), self.lower, self.upper)
        self._qd = np.zeros(n)

    @property
    def q(self) -> np.ndarray:
        """(n,): the current commanded joint positions in [rad]."""
        return self._q.copy()

    @property
    def qd(self) -> np.ndarray:
        """(n,): the current commanded joint velocities in [rad/s]."""
        return self._qd.copy()

    @property
    def at_rest(self) -> bool:
        """Whether every joint's commanded velocity is below 1e-9 [rad/s]."""
        return bool(np.max(np.abs(self._qd)) < 1e-9)

    def reset(self, q: np.ndarray) -> None:
        """Start from joint positions q (n,) in [rad], at rest."""
        q = np.asarray(q, dtype=np.float64)
        if q.shape != self._q.shape or not np.all(np.isfinite(q)):
            raise InvalidInputError(f"q must be finite with shape {self._q.shape}, got {q}")
        self._q = np.clip(q, self.lower, self.upper)
        self._qd = np.zeros_like(self._q)

    def _desired_velocity(self, goal: np.ndarray) -> np.ndarray:
        e = goal - self._q
        dist = np.abs(e)
        dv, dt = self._dv, self.dt_s
        # Fastest speed from which braking at `a` in steps of dt stops within `dist`
        # (dv = a·dt, so dv·dt = a·dt²).
        v_brake = dv * (np.sqrt(0.25 + 2.0 * dist / (dv * dt)) - 0.5)
        speed = np.minimum(np.minimum(self.velocity_limits, v_brake), dist / dt)
        return np.sign(e) * speed

    def _cap_tool_speed(self, v: np.ndarray) -> np.ndarray:
        """``v`` (n,) [rad/s] scaled down so that |J(q) v| stays within the tool-speed cap."""
        if self.tool_jacobian is None or self.tool_speed_limit is None:
            return v
        speed = float(np.linalg.norm(self.tool_jacobian(self._q) @ v))
        return v * (self.tool_speed_limit / speed) if speed > self.tool_speed_limit else v

    def _cap_within_acceleration(self, v: np.ndarray, lo: np.ndarray,
                                 hi: np.ndarray) -> np.ndarray:
        """Bring ``v`` (n,) [rad/s], already inside the acceleration box [lo, hi], under the
        tool-speed cap without leaving the box.

        The per-joint acceleration clip keeps part of the previous velocity when the goal
        changes direction, and that mix can move the tool faster than the cap. The result
        lies on the segment from the previous velocity (inside the box, and within the cap
        up to the change of J over one tick) to ``v``: as close to ``v`` as the cap allows.
        """
        if self.tool_jacobian is None or self.tool_speed_limit is None:
            return v
        J, cap = self.tool_jacobian(self._q), self.tool_speed_limit
        if float(np.linalg.norm(J @ v)) <= cap:
            return v
        base = np.clip(self._cap_tool_speed(self._qd), lo, hi)
        u, w = J @ base, J @ (v - base)
        ww, uw, uu = float(w @ w), float(u @ w), float(u @ u)
        if uu >= cap * cap or ww <= 0.0:
            return base
        a = (-uw + np.sqrt(max(uw * uw - ww * (uu - cap * cap), 0.0))) / ww
        return base + min(max(a, 0.0), 1.0) * (v - base)

    def step(self, goal: np.ndarray | None) -> np.ndarray:
        """Advance one period toward ``goal`` (n,) [rad], or brake to rest when None.

        Returns the new commanded joint positions (n,) in [rad].
        """
        if goal is None:
            v = np.zeros_like(self._qd)
        else:
            goal = np.asarray(goal, dtype=np.float64)
            if goal.shape != self._q.shape or not np.all(np.isfinite(goal)):
                raise InvalidInputError(f"goal must be finite with shape {self._q.shape}")
            v = self._cap_tool_speed(self._desired_velocity(np.clip(goal, self.lower,
                                                                    self.upper)))
        dt, dv = self.dt_s, self._dv
        v = np.clip(v, self._qd - dv, self._qd + dv)
        v = np.clip(v, -self.velocity_limits, self.velocity_limits)
        if goal is not None:
            v = self._cap_within_acceleration(v, self._qd - dv, self._qd + dv)
        q_new = self._q + v * dt
        hit = (q_new < self.lower) | (q_new > self.upper)
        if np.any(hit):
            q_new = np.clip(q_new, self.lower, self.upper)
            v = (q_new - self._q) / dt
        self._q, self._qd = q_new, v
        return self._q.copy()
