"""The control loop: safety → IK → motion limiter → bridge, at a fixed rate in one thread.

Producers (the pipeline worker, the UI, the HTTP API) call :meth:`RobotController.set_target`
with a tool position in R whenever they have one; the loop always uses the newest. The loop
publishes an immutable :class:`RobotState` every tick; readers take
:attr:`RobotController.state` and never block the loop.

Rules the loop keeps:
- it follows a Cartesian target only while targets keep arriving (watchdog); once they are
  older than ``watchdog_timeout_s`` it brakes to rest and the bridge stops publishing;
- a latched e-stop does the same until :meth:`RobotController.reset`;
- the tool walks a straight line in R toward the target at the tool speed cap (a
  Cartesian setpoint the IK solves for), so it stays inside W's (convex) box;
- ``go_home`` runs without a command stream: the tool goes along a straight line to its
  home point, then the joints settle into the home pose (e-stop and any new target
  cancel it);
- a real robot (a bridge that ``needs_measured_start``) is moved only while its joint
  states are fresh: when they stop, the loop holds as it does for a dropped link;
- any exception in a tick is recorded in the state, and the robot holds.
"""

from __future__ import annotations

import logging
import threading
import time
from collections.abc import Callable

import numpy as np

from app.errors import RobotError, SafetyError
from app.robot.bridges.base import RobotBridge
from app.robot.bridges.sim import SimBridge
from app.robot.config import RobotConfig
from app.robot.control_types import ControllerConfig, Mode, RobotState
from app.robot.ik import IKSolver
from app.robot.model import RobotModel
from app.robot.motion import JointLimits, MotionLimiter
from app.robot.safety import (
    EStop,
    SafeTarget,
    SafetyStage,
    Watchdog,
    is_finite_time,
)
from app.robot.workspace import Workspace
from app.types import readonly_copy
from app.worker import Worker

_log = logging.getLogger(__name__)


class RobotController:
    """Owns the fixed-rate control loop of one robot.

    model: the robot; ik: its IK; workspace: W (targets are clipped to it; the IK keeps the
    tool normal to it); bridge: where commands go (a :class:`SimBridge` by default);
    clock: the monotonic clock in [s] (``time.monotonic``).
    """

    def __init__(self, model: RobotModel, workspace: Workspace,
                 bridge: RobotBridge | None = None, config: ControllerConfig | None = None,
                 ik: IKSolver | None = None,
                 clock: Callable[[], float] = time.monotonic) -> None:
        self.config = config or ControllerConfig()
        cfg = self.config
        if cfg.rate_hz <= 0:
            raise RobotError(f"rate_hz must be > 0 [Hz], got {cfg.rate_hz}")
        self.model = model
        self.workspace = workspace
        self.bridge: RobotBridge = bridge if bridge is not None else SimBridge()
        self.ik = ik or IKSolver(model, cfg.ik, tool_axis_target=-workspace.normal_R)
        self.safety = SafetyStage(workspace)
        self.watchdog = Watchdog(cfg.safety.watchdog_timeout_s)
        self.estop_latch = EStop()
        dt = 1.0 / cfg.rate_hz
        vmax = np.asarray(model.config.velocity_limits) * cfg.motion.velocity_scale
        cap = cfg.motion.tool_speed_limit or model.config.tool_speed_limit
        limits = JointLimits(vmax, np.asarray(model.config.acceleration_limits), model.lower,
                             model.upper)
        self.limiter = MotionLimiter(limits, self.ik.tool_jacobian, cap, dt)
        self._clock = clock
        self._lock = threading.Lock()
        self._pending: tuple[SafeTarget, float] | None = None
        self._home_requested = False
        self._mode = Mode.IDLE
        self._target: np.ndarray | None = None
        self._requested: np.ndarray | None = None
        self._clipped = False
        self._ik_q: np.ndarray | None = None
        self._setpoint: np.ndarray | None = None
        self._setpoint_step_m = (cfg.setpoint_speed or model.config.tool_speed_limit) * dt
        self._ik_error = float("nan")
        self._ik_reached = False
        self._error: str | None = None
        self._tick = 0
        self._worker = Worker("robot-control", self.tick, period_s=1.0 / self.config.rate_hz,
                              on_error=self._tick_failed)
        self._home_tool = self.ik.fk(model.home_q)
        start = self.bridge.measured_q()
        self.limiter.reset(model.home_q if start is None else start)
        self._state = self._snapshot(clock())

    @classmethod
    def for_robot(cls, robot: RobotConfig, bridge: RobotBridge | None = None,
                  config: ControllerConfig | None = None) -> RobotController:
        """A controller for a robot description, with its default workspace W."""
        return cls(RobotModel(robot), Workspace(robot.workspace), bridge, config)

    # -- commands (any thread) -------------------------------------------------------

    def set_target(self, target_R: object, now_s: float | None = None) -> None:
        """Ask the tool to go to ``target_R`` (3,) in R, [m]; feeds the watchdog.

        now_s: when the target was produced, in [s] on the controller's clock
        (``time.monotonic()``; a frame's capture time is right); now by default.

        Raises SafetyError (and records it in the state) for a non-finite or malformed
        target or time, or while the e-stop is latched; the robot then holds.
        """
        now = self._clock() if now_s is None else now_s
        self._refuse_while_estopped()
        safety = self.safety
        try:
            if not is_finite_time(now):              # NaN or inf: the watchdog never trips
                raise SafetyError(f"target time must be a finite time in [s] on the "
                                  f"controller's clock (time.monotonic()), got {now_s!r}; refused")
            ahead_s = now - self._clock()
            if ahead_s > self.config.safety.future_tolerance_s:   # would keep the watchdog fresh
                raise SafetyError(f"target time is {ahead_s:.3f} s ahead of the controller's "
                                  "clock (time.monotonic()); stamp targets with their capture "
                                  "time, never a later one; refused")
            checked = safety.check(target_R)
        except SafetyError as exc:
            with self._lock:
                self._error = str(exc)
                self._pending = None
            self.watchdog.clear()
            raise
        with self._lock:
            # An e-stop or a new W that came while the target was being checked wins: the
            # target must not be stored after them (estop and set_workspace drop it first).
            estop = self.estop_latch.reason
            stored = estop is None and self.safety is safety
            if stored:
                self._pending = (checked, now)
                self._home_requested = False
        if estop is not None:
            raise SafetyError(f"e-stop latched ({estop}); reset it first")
        if not stored:
            self.set_target(target_R, now)           # W changed meanwhile: check it again
            return
        self.watchdog.feed(now)

    def hold(self) -> None:
        """Stop following targets: the robot brakes to rest and holds."""
        with self._lock:
            self._pending = None
        self.watchdog.clear()

    def go_home(self) -> None:
        """Move to the home pose (no command stream needed; e-stop or a target cancels)."""
        self._refuse_while_estopped()
        with self._lock:
            self._refuse_while_estopped()            # an e-stop that came meanwhile wins
            self._pending = None
            self._home_requested = True
        self.watchdog.clear()

    def _refuse_while_estopped(self) -> None:
        if self.estop_latch.engaged:
            raise SafetyError(f"e-stop latched ({self.estop_latch.reason}); reset it first")

    def estop(self, reason: str = "operator e-stop") -> None:
        """Latch the e-stop: the robot brakes to rest and nothing moves until reset."""
        self.estop_latch.trip(reason)
        self.watchdog.clear()
        with self._lock:
            self._pending = None
            self._home_requested = False

    def reset(self) -> None:
        """Release the e-stop and clear the last error; the robot stays at rest."""
        self.estop_latch.reset()
        with self._lock:
            self._error = None

    def set_workspace(self, workspace: Workspace) -> None:
        """Use another W (e.g. a fresh calibration); the robot holds until a new target."""
        with self._lock:
            self._pending = None
            self.workspace = workspace
            self.safety = SafetyStage(workspace)
        self.watchdog.clear()
        if self.ik.tool_axis_target is not None:     # the axis task may be off (axis_weight 0)
            self.ik.set_tool_axis_target(-workspace.normal_R)

    # -- the loop --------------------------------------------------------------------

    @property
    def state(self) -> RobotState:
        """The latest snapshot (immutable; cheap to read from any thread)."""
        return self._state

    @property
    def running(self) -> bool:
        """Whether the loop thread runs."""
        return self._worker.running

    def start(self) -> None:
        """Open the bridge and start the loop thread."""
        if self.running:
            return
        self.bridge.open()
        self._worker.start()

    def stop(self) -> None:
        """Stop the loop thread and close the bridge (the robot holds)."""
        self._worker.stop(timeout_s=2.0)
        self.bridge.hold()
        self.bridge.close()

    def __enter__(self) -> RobotController:
        self.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self.stop()

    def _tick_failed(self, exc: Exception) -> None:
        """A tick failed outside its own error handling: the loop owns the watchdog, so it
        must outlive a bridge; the error is kept and the robot holds."""
        _log.error("control tick failed outside its own error handling", exc_info=exc)
        with self._lock:
            self._error = f"{type(exc).__name__}: {exc}"
            self._pending = None
            self._home_requested = False

    def _resync(self) -> None:
        """Before moving again after a hold, start from where the robot really is."""
        measured = self.bridge.measured_q()
        if measured is None and self.bridge.needs_measured_start:
            raise RobotError(f"no joint states from the robot ({self.bridge.name} bridge); "
                             "holding until it reports where it is")
        if measured is not None and (self.bridge.needs_measured_start or self.limiter.at_rest):
            # A real robot stopped when the commands stopped: its joints are the truth.
            self.limiter.reset(measured)
        self._ik_q = None
        self._setpoint = None

    def tick(self, now_s: float | None = None) -> RobotState:
        """Run one control cycle at time ``now_s`` [s] and publish its snapshot."""
        now = self._clock() if now_s is None else now_s
        try:
            self._cycle(now)
        except Exception as exc:  # a failing tick must never leave the robot moving
            with self._lock:
                self._error = f"{type(exc).__name__}: {exc}"
                self._pending = None
                self._home_requested = False
            self._mode = Mode.HOLD
            self.watchdog.clear()
            self.limiter.step(None)
            self.bridge.hold()
        self._tick += 1
        self._state = self._snapshot(now)
        return self._state

    def _cycle(self, now: float) -> None:
        with self._lock:
            pending = self._pending
            home = self._home_requested
        previous = self._mode
        if self.estop_latch.engaged:
            self._mode = Mode.ESTOP
        elif home:
            self._mode = Mode.HOME
        elif pending is not None and not self.watchdog.stale(now):
            self._mode = Mode.FOLLOW
        elif pending is not None or previous in (Mode.FOLLOW, Mode.HOLD):
            self._mode = Mode.HOLD
        else:
            self._mode = Mode.IDLE
        moving = self._mode in (Mode.FOLLOW, Mode.HOME)
        if moving and not self.bridge.status().connected:
            raise RobotError(f"robot link down ({self.bridge.name} bridge); holding")
        if moving and previous not in (Mode.FOLLOW, Mode.HOME):
            self._resync()
        elif moving and self.bridge.needs_measured_start and self.bridge.measured_q() is None:
            raise RobotError(f"no fresh joint states from the robot ({self.bridge.name} "
                             "bridge): it may have stopped or its state publisher is down; "
                             "holding until they arrive and a new target is sent")
        if self._mode is Mode.FOLLOW and pending is not None:
            checked = pending[0]
            self._target, self._requested, self._clipped = (
                checked.position, checked.requested, checked.clipped)
            setpoint = self._advance_setpoint(checked.position, self.ik.fk(self.limiter.q))
            q = self.limiter.step(self._solve(setpoint))
            self.bridge.send(q, self.limiter.qd)
        elif self._mode is Mode.HOME:
            self._target = self._requested = None
            home_tool = self._home_tool
            tool = self.ik.fk(self.limiter.q)
            if self._setpoint is not None or np.linalg.norm(tool - home_tool) > 1e-3:
                # First the tool goes to its home point along a straight line (inside W) …
                setpoint = self._advance_setpoint(home_tool, tool)
                goal = self._solve(setpoint)
                if np.allclose(setpoint, home_tool) and np.linalg.norm(tool - home_tool) <= 1e-3:
                    self._setpoint = None
            else:
                # … then the joints settle into the home pose (the tool barely moves).
                goal = self.model.home_q
                self._ik_q, self._ik_error, self._ik_reached = goal, float("nan"), False
            q = self.limiter.step(goal)
            self.bridge.send(q, self.limiter.qd)
            if self.limiter.at_rest and np.allclose(q, self.model.home_q, atol=1e-6):
                with self._lock:
                    self._home_requested = False
        else:
            self._setpoint = None
            self.limiter.step(None)
            self.bridge.hold()

    def _solve(self, setpoint: np.ndarray) -> np.ndarray:
        """IK for ``setpoint`` (3,) [m] in R, warm-started from the last solution (else from
        the commanded joints); records it and returns its joints (n,) [rad]."""
        seed = self.limiter.q if self._ik_q is None else self._ik_q
        result = self.ik.solve(setpoint, seed, max_iterations=self.config.ik_iterations_per_tick)
        self._ik_q, self._ik_error, self._ik_reached = result.q, result.error_m, result.reached
        return result.q

    def _advance_setpoint(self, target: np.ndarray, tool: np.ndarray) -> np.ndarray:
        """Walk the setpoint along the straight line to ``target`` (3,) [m] in R.

        tool: (3,) the tool point at the commanded joints, [m] in R.
        It starts at the tool; it advances by at most ``setpoint_speed * dt`` per tick and
        only while the commanded tool keeps up. When the IK could not reach it (the edge of
        the reach), it restarts from the tool, so the arm settles at the nearest point.
        """
        lag = np.inf if self._setpoint is None else float(np.linalg.norm(tool - self._setpoint))
        if self._setpoint is None or (lag > self.config.setpoint_lead_m and not self._ik_reached):
            self._setpoint, lag = tool, 0.0
        if lag <= self.config.setpoint_lead_m:
            step = target - self._setpoint
            dist = float(np.linalg.norm(step))
            if dist <= self._setpoint_step_m:
                self._setpoint = target.copy()
            else:
                self._setpoint = self._setpoint + step * (self._setpoint_step_m / dist)
        return self._setpoint

    def _snapshot(self, now: float) -> RobotState:
        q = self.limiter.q
        tool = self.ik.fk(q)
        target = self._target if self._mode in (Mode.FOLLOW, Mode.HOLD) else None
        reached = bool(target is not None and self._ik_reached
                       and np.linalg.norm(tool - target) <= self.ik.config.reached_tolerance_m)
        setpoint = self._setpoint if self._mode is Mode.FOLLOW else None
        measured = self.bridge.measured_q()
        return RobotState(
            t_s=now, tick=self._tick, mode=self._mode, joint_names=self.model.joint_names,
            q=readonly_copy(q), qd=readonly_copy(self.limiter.qd), measured_q=readonly_copy(measured),
            tool_position=readonly_copy(tool), target=readonly_copy(target), setpoint=readonly_copy(setpoint),
            requested_target=None if target is None else readonly_copy(self._requested),
            clipped=self._clipped and target is not None,
            ik_q=readonly_copy(self._ik_q),
            ik_error_m=self._ik_error if target is not None else float("nan"),
            reached=reached, estop=self.estop_latch.engaged,
            estop_reason=self.estop_latch.reason, watchdog_stale=self.watchdog.stale(now),
            command_age_s=self.watchdog.age(now), at_rest=self.limiter.at_rest,
            bridge=self.bridge.status(), error=self._error,
        )
