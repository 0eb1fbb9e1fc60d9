"""Inverse kinematics of the tool point with PlaCo, wrapped in one class.

Inside: a PlaCo ``KinematicsSolver`` on the URDF (floating base masked), with a position
task on the tool frame, an optional axis task keeping the tool's axis along a direction
(normal to W, into the pane), a posture task toward the home pose, joint limits and joint
velocity limits, and a small damping of the joint step. Each iteration is one QP step of
``dt_s`` seconds of joint motion at most ``velocity_limits``, aimed at most
``max_task_error_m`` toward the target (clamped error). At its edges the class speaks
numpy arrays in the robot's joint order ([rad]) and tool positions in R ([m]); PlaCo's
state vector and named joints stay inside.
"""

from __future__ import annotations

import threading
from dataclasses import dataclass

import numpy as np
import placo

from app.errors import InvalidInputError, RobotError
from app.robot.model import RobotModel


@dataclass(frozen=True)
class IKConfig:
    """Settings of :class:`IKSolver`.

    dt_s: pseudo-time of one iteration in [s]; with the velocity limits it bounds the step
        of joint j to ``dt_s * velocity_limits[j]`` [rad].
    max_iterations: QP steps per ``solve`` call at most.
    tolerance_m: stop iterating once the tool is this close to the target, [m].
    reached_tolerance_m: ``IKResult.reached`` is true when the remaining error is at most
        this, [m].
    stall_rad: stop early when one iteration moves no joint by more than this, [rad]
        (the solver has settled: the target is out of reach or blocked by a limit).
    position_weight: weight of the tool position task (the main task).
    axis_weight: weight of the tool-axis task; 0 disables it.
    posture_weight: weight of the task pulling the joints toward home; it only picks among
        the redundant solutions, so it is tiny (1e-6 costs micrometres of position error;
        1e-4 would already cost about 0.5 mm).
    tool_axis: (3,) axis of the tool frame that the axis task aligns, unit-less.
    max_task_error_m: each iteration aims at most this far from the current tool point
        toward the target, [m] (a clamped task error: uniform steps, no overshoot).
    damping: weight of the joint-step regularisation (damped least squares); it keeps
        steps bounded near singular poses, e.g. the fully stretched arm reaching for an
        unreachable target, where undamped steps flip back and forth.
    """

    dt_s: float = 0.02
    max_iterations: int = 100
    tolerance_m: float = 1e-4
    reached_tolerance_m: float = 1e-3
    stall_rad: float = 1e-6
    position_weight: float = 1.0
    axis_weight: float = 0.1
    posture_weight: float = 1e-6
    tool_axis: tuple[float, float, float] = (0.0, 0.0, 1.0)
    max_task_error_m: float = 0.05
    damping: float = 0.01


@dataclass(frozen=True)
class IKResult:
    """The outcome of one :meth:`IKSolver.solve` call.

    q: (n,) joint positions in [rad], always within the joint limits.
    tool_position: (3,) the tool point at ``q`` in R, [m].
    error_m: distance in [m] from the tool point to the target.
    reached: ``error_m <= reached_tolerance_m``. When false, ``q`` is the nearest pose the
        solver found within this call's motion bound; calling again continues from it.
    iterations: QP steps taken.
    """

    q: np.ndarray
    tool_position: np.ndarray
    error_m: float
    reached: bool
    iterations: int


class IKSolver:
    """PlaCo IK for the tool point of one robot.

    model: the robot (URDF, joint order, limits, home).
    velocity_limits: (n,) joint speed limits in [rad/s] (the robot.yaml's by default).
    tool_axis_target: (3,) direction in R the tool axis should point along (for W, minus
        its normal: into the pane); None disables the axis task.

    Thread-safe: every public method holds one lock, since PlaCo's robot state is used
    by all of them (the control loop and the UI may call the same solver).
    """

    def __init__(self, model: RobotModel, config: IKConfig | None = None,
                 velocity_limits: np.ndarray | None = None,
                 tool_axis_target: np.ndarray | None = None) -> None:
        self.model = model
        self.config = config or IKConfig()
        self._lock = threading.RLock()
        cfg = self.config
        if cfg.dt_s <= 0 or cfg.max_iterations < 1:
            raise InvalidInputError("IKConfig.dt_s must be > 0 and max_iterations >= 1")
        self._robot = placo.RobotWrapper("", placo.Flags.ignore_collisions, model.kinematics_urdf)
        names = list(self._robot.joint_names())
        self._index = np.array([self._robot.get_joint_offset(n) for n in model.joint_names])
        self._v_index = np.array([self._robot.get_joint_v_offset(n) for n in model.joint_names])
        vmax = np.asarray(model.config.velocity_limits if velocity_limits is None
                          else velocity_limits, dtype=np.float64)
        if vmax.shape != (model.n_joints,) or np.any(vmax <= 0):
            raise InvalidInputError(f"velocity_limits must be ({model.n_joints},) positive [rad/s]")
        self.velocity_limits = vmax
        for name, v in zip(model.joint_names, vmax):
            self._robot.set_velocity_limit(name, float(v))
        solver = placo.KinematicsSolver(self._robot)
        solver.mask_fbase(True)
        for name in names:
            if name not in model.joint_names:
                solver.mask_dof(name)  # joints the robot.yaml does not control stay at 0
        solver.enable_joint_limits(True)
        solver.enable_velocity_limits(True)
        solver.dt = cfg.dt_s
        self._solver = solver
        self._position = solver.add_position_task(model.config.tool_frame, np.zeros(3))
        self._position.configure("tool_position", "soft", cfg.position_weight)
        self._axis = None
        self._axis_target: np.ndarray | None = None
        if tool_axis_target is not None and cfg.axis_weight > 0:
            self._axis = solver.add_axisalign_task(
                model.config.tool_frame, np.asarray(cfg.tool_axis, float), np.array([1.0, 0, 0]))
            self._axis.configure("tool_axis", "soft", cfg.axis_weight)
            self.set_tool_axis_target(tool_axis_target)
        if cfg.damping > 0:
            solver.add_regularization_task(cfg.damping)
        self._posture = solver.add_joints_task()
        self._posture.configure("posture", "soft", cfg.posture_weight)
        self.set_posture(model.home_q)
        self._tool_frame = model.config.tool_frame

    @property
    def tool_axis_target(self) -> np.ndarray | None:
        """(3,) unit direction in R for the tool axis, or None when the axis task is off."""
        return None if self._axis_target is None else self._axis_target.copy()

    def set_tool_axis_target(self, direction_R: np.ndarray) -> None:
        """Point the tool axis along ``direction_R`` (3,) in R (normalised here)."""
        with self._lock:
            if self._axis is None:
                raise RobotError("the axis task is disabled "
                                 "(IKConfig.axis_weight = 0 or no tool_axis_target)")
            d = np.asarray(direction_R, dtype=np.float64)
            n = float(np.linalg.norm(d)) if d.shape == (3,) else 0.0
            if not np.isfinite(n) or n < 1e-9:
                raise InvalidInputError(
                    f"tool axis direction must be a non-zero (3,) vector, got {d}")
            self._axis_target = d / n
            self._axis.targetAxis_world = self._axis_target

    def set_posture(self, q: np.ndarray) -> None:
        """The joint positions (n,) in [rad] the posture task pulls toward."""
        with self._lock:
            q = self.model.check_q(q, "posture")
            self._posture.set_joints(dict(zip(self.model.joint_names, q.tolist())))

    def _set_q(self, q: np.ndarray) -> None:
        state = self._robot.state.q
        state[self._index] = q
        self._robot.update_kinematics()

    def _get_q(self) -> np.ndarray:
        return np.array(self._robot.state.q[self._index])

    def _tool(self) -> np.ndarray:
        return np.array(self._robot.get_T_world_frame(self._tool_frame)[:3, 3])

    def fk(self, q: np.ndarray) -> np.ndarray:
        """(3,): the tool point in R, [m], for q (n,) in [rad], by PlaCo (pinocchio)."""
        with self._lock:
            self._set_q(self.model.check_q(q))
            return self._tool()

    def tool_transform(self, q: np.ndarray) -> np.ndarray:
        """T_robot_tool (4, 4) for q (n,) in [rad], by PlaCo (pinocchio)."""
        with self._lock:
            self._set_q(self.model.check_q(q))
            return np.array(self._robot.get_T_world_frame(self._tool_frame))

    def tool_jacobian(self, q: np.ndarray) -> np.ndarray:
        """(3, n): d(tool point in R)/dq at q (n,), in [m/rad]."""
        with self._lock:
            self._set_q(self.model.check_q(q))
            J = self._robot.frame_jacobian(self._tool_frame, "local_world_aligned")
            return np.array(J[:3, self._v_index])

    def _aim(self, target: np.ndarray) -> float:
        """Point the position task at the target, clamped; returns the true error [m]."""
        tool = self._tool()
        e = target - tool
        dist = float(np.linalg.norm(e))
        limit = self.config.max_task_error_m
        self._position.target_world = target if dist <= limit else tool + e * (limit / dist)
        return dist

    def step(self, target_R: np.ndarray) -> float:
        """One QP iteration toward ``target_R`` (3,) [m] from the current internal state.

        It continues from the joints the previous call left (``fk`` sets them). Returns
        the distance to the target after the step, [m]. (The benchmark times exactly this.)
        """
        with self._lock:
            self._aim(target_R)
            try:
                self._solver.solve(True)
            except RuntimeError as exc:
                raise RobotError(f"PlaCo IK failed: {exc}") from None
            self._robot.update_kinematics()
            return float(np.linalg.norm(self._tool() - target_R))

    def solve(self, target_R: np.ndarray, q_seed: np.ndarray,
              max_iterations: int | None = None) -> IKResult:
        """Joint positions that put the tool at ``target_R``, starting from ``q_seed``.

        target_R: (3,) tool position in R, [m]; must be finite.
        q_seed: (n,) start joint positions in [rad] (clipped into the limits first).
        max_iterations: override of ``IKConfig.max_iterations`` for this call.
        The motion within one call is bounded: joint j moves at most
        ``iterations * dt_s * velocity_limits[j]`` [rad] from the (clipped) seed.
        """
        target = np.asarray(target_R, dtype=np.float64)
        if target.shape != (3,) or not np.all(np.isfinite(target)):
            raise InvalidInputError(
                f"IK target must be a finite (3,) position in [m], got {target}")
        q0 = np.clip(self.model.check_q(q_seed, "q_seed"), self.model.lower, self.model.upper)
        with self._lock:
            cfg = self.config
            n_iter = cfg.max_iterations if max_iterations is None else int(max_iterations)
            self._set_q(q0)
            error = float(np.linalg.norm(self._tool() - target))
            iterations = 0
            q_prev = q0
            while iterations < n_iter and error > cfg.tolerance_m:
                error = self.step(target)
                iterations += 1
                q_now = self._get_q()
                if float(np.max(np.abs(q_now - q_prev))) < cfg.stall_rad:
                    break
                q_prev = q_now
            q = np.clip(self._get_q(), self.model.lower, self.model.upper)
            return IKResult(q=q, tool_position=self._tool(), error_m=error,
                            reached=error <= cfg.reached_tolerance_m, iterations=iterations)
