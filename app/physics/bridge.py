"""The physics robot: robosuite's Sawyer in a MuJoCo scene on W, stepped in its own worker.

The controller's joint commands (the same IK, limiter, safety checks and deadman as every
bridge) become the targets of the arm's position servos; the physics runs at
``1 / timestep`` (500 Hz) in the ``physics`` :class:`~app.worker.Worker`, paced to the
wall clock. The fingers follow :meth:`MujocoBridge.set_gripper` (the pinch state). Objects
are held by contact and friction only.

Measured joints are the simulated ones. After a physics fault (unstable, an object off the
table) the bridge reports itself disconnected with the reason: the controller holds and the
page shows why, until :meth:`MujocoBridge.new_episode`.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from app.errors import ConfigError
from app.physics.world import PhysicsState, PhysicsWorld
from app.robot.bridges.base import BridgeStatus
from app.worker import Worker


@dataclass(frozen=True)
class MujocoBridgeConfig:
    """Settings of :class:`MujocoBridge`.

    worker_period_s: how often the physics worker wakes [s]; each wake runs the steps that
        bring simulated time up to the wall clock (5 steps of 2 ms at 0.01 s).
    max_lag_s: when the physics falls this far behind the wall clock [s] (a loaded
        machine), it skips ahead instead of running faster to catch up; counted in
        :attr:`MujocoBridge.lag_skips`.
    """

    worker_period_s: float = 0.01
    max_lag_s: float = 0.1

    def __post_init__(self) -> None:
        if not 0 < self.worker_period_s <= 0.05:
            raise ConfigError(f"worker_period_s must lie in (0, 0.05] [s], got "
                              f"{self.worker_period_s}")


class MujocoBridge:
    """:class:`app.robot.bridges.base.RobotBridge` onto a :class:`PhysicsWorld`.

    world: the scene's physics. config: pacing. clock: monotonic time [s].
    """

    name = "mujoco"
    needs_measured_start = False

    def __init__(self, world: PhysicsWorld, config: MujocoBridgeConfig | None = None,
                 clock: Callable[[], float] = time.monotonic) -> None:
        self.world = world
        self.config = config or MujocoBridgeConfig()
        self._clock = clock
        self._lock = threading.Lock()
        self._target: np.ndarray | None = None
        self._gripper_closed = False
        self._reset_seed: int | None = None
        self._new_scene = None
        self._scene_taken: Callable[[], None] | None = None
        self._publishing = False
        self._sent = 0
        self._wall0: float | None = None
        self._sim0 = 0.0
        self.lag_skips = 0
        """Times the physics skipped ahead because it had fallen behind the wall clock."""
        self.simulated_s = 0.0
        """Simulated time stepped since the bridge was made, over every episode [s]."""
        self.step_s: list[float] = []
        """Wall time of recent single physics steps [s] (the benchmark reads them)."""
        self._listeners: list[Callable[[PhysicsState], None]] = []
        self._worker = Worker("physics", self._wake, period_s=self.config.worker_period_s)

    # -- RobotBridge -----------------------------------------------------------------------
    def open(self) -> None:
        """Start stepping the physics in real time."""
        if not self._worker.running:
            self._wall0 = None
            self._worker.start()

    def close(self) -> None:
        """Stop the physics worker (the scene stays as it was)."""
        self.hold()
        self._worker.stop()

    def send(self, q: np.ndarray, qd: np.ndarray) -> None:
        """New servo targets q (7,) [rad] (qd is not used: the servos damp by themselves)."""
        with self._lock:
            self._target = np.array(q, dtype=np.float64)
            self._publishing = True
            self._sent += 1

    def hold(self) -> None:
        """The servos keep the last target: the arm holds where it was sent."""
        with self._lock:
            self._publishing = False

    def measured_q(self) -> np.ndarray | None:
        """(7,) the simulated joints [rad]."""
        return self.world.state.arm_q.copy()

    def status(self) -> BridgeStatus:
        """Disconnected, with the reason, after a physics fault."""
        fault = self.world.state.fault
        with self._lock:
            return BridgeStatus(self.name, fault is None, self._publishing, self._sent,
                                error=fault)

    # -- the scene -------------------------------------------------------------------------
    def set_gripper(self, closed: bool) -> None:
        """Close (True) or open the fingers from the next physics step on."""
        with self._lock:
            self._gripper_closed = bool(closed)

    @property
    def gripper_closed(self) -> bool:
        """The commanded finger state."""
        return self._gripper_closed

    def new_episode(self, seed: int | None = None) -> None:
        """Reset the scene on the physics thread: arm home, gripper open, objects and bin
        drawn from ``seed`` (the next seed by default). The controller must hold meanwhile."""
        with self._lock:
            self._reset_seed = self.world.state.seed + 1 if seed is None else int(seed)
            self._target = None
            self._gripper_closed = False

    def replace_scene(self, scene, seed: int | None = None,
                      taken: Callable[[], None] | None = None) -> None:
        """Step ``scene`` (an :class:`app.physics.scene.Scene`, e.g. the table rebuilt on a
        recalibrated W) from the next wake on, as a new episode drawn from ``seed`` (the
        next seed by default); ``taken()`` is called on the physics thread once it steps
        it. The controller must hold meanwhile."""
        with self._lock:
            self._new_scene, self._scene_taken = scene, taken
            self._reset_seed = self.world.state.seed + 1 if seed is None else int(seed)
            self._target = None
            self._gripper_closed = False

    @property
    def pending_scene(self):
        """The scene :meth:`replace_scene` was given and the physics thread has not yet
        taken, or None."""
        with self._lock:
            return self._new_scene

    def state(self) -> PhysicsState:
        """The scene's latest immutable snapshot."""
        return self.world.state

    def add_listener(self, listener: Callable[[PhysicsState], None]) -> None:
        """Call ``listener(state)`` on the physics thread after every wake."""
        self._listeners.append(listener)

    def advance(self, n_steps: int) -> PhysicsState:
        """Apply the inputs and run ``n_steps`` steps now, on the caller's thread (for a
        simulation driven by its own clock, when the worker is not started)."""
        if self._worker.running:
            raise ConfigError("advance() steps the physics itself: do not also open() it")
        return self._run(n_steps)

    # -- the physics thread ----------------------------------------------------------------
    def _wake(self) -> None:
        now = self._clock()
        dt = self.world.model.opt.timestep
        if self._wall0 is None:
            self._wall0, self._sim0 = now, self.world.state.time_s
        behind = (now - self._wall0) - (self.world.state.time_s - self._sim0)
        if behind > self.config.max_lag_s:
            self.lag_skips += 1
            self._wall0, self._sim0 = now, self.world.state.time_s
            behind = 0.0
        n = int(behind / dt)
        if n > 0:
            self._run(n)

    def _run(self, n: int) -> PhysicsState:
        with self._lock:
            target, closed, seed = self._target, self._gripper_closed, self._reset_seed
            scene, self._new_scene = self._new_scene, None
            taken, self._scene_taken = (self._scene_taken, None) if scene is not None \
                else (None, self._scene_taken)
            self._reset_seed = None
            if seed is not None:
                self._wall0 = None
        world = self.world
        if scene is not None and seed is not None:
            state = world.replace_scene(scene, seed)
            if taken is not None:
                taken()
        elif seed is not None:
            state = world.reset(seed)
        else:
            if target is not None:
                world.set_arm_target(target)
            world.set_gripper(closed)
            t0 = time.perf_counter()
            state = world.step(n)
            self.simulated_s += n * world.model.opt.timestep
            self.step_s = (self.step_s + [(time.perf_counter() - t0) / n])[-256:]
        for listener in self._listeners:
            listener(state)
        return state


def open_mujoco_bridge(robot, workspace, scene_config=None,
                       config: MujocoBridgeConfig | None = None) -> MujocoBridge:
    """The bridge onto a fresh scene for ``robot`` (a RobotConfig; its home pose starts each
    episode) on ``workspace`` (a Workspace: W of the profile). RobotError naming
    ``handsfree robots fetch sawyer`` when the MJCF is not cached."""
    from app.physics.scene import build_scene
    from app.robot.description import cached_mjcf

    scene = build_scene(cached_mjcf(robot.name), workspace, scene_config)
    return MujocoBridge(PhysicsWorld(scene, np.asarray(robot.home_q)), config)
