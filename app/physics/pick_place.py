"""Pick-and-place by gesture, in the paper's spirit: point, and the robot goes there.

:class:`PickPlacePort` sits between the pipeline and the robot (a
:class:`app.teleop.ports.RobotPort` over :class:`app.teleop.robot_port.RobotAdapter`) with
the physics bridge:

- **point-and-go**: every target the gestures make (a discrete pick, or the continuous
  clutch) keeps its place on W but is lifted to the hover height ``hover_m`` above the
  table, the gripper pointing into it;
- **pinch**: a PINCH with the fingers open runs a *grasp* at the hover point (descend to
  ``grasp_m``, close, lift back); a PINCH with them closed runs a *release* (descend to
  ``release_m``, open, lift). The fingers move only at the bottom of a descent; a PINCH
  while an action runs is ignored.

While a grasp or release runs, the port drives it on every frame, also when the gestures
would hold (the hand left the view); a FIST, the deadman, an e-stop or a lost control all
stop it and the robot holds as always. Heights are along W's normal z_W [m].
"""

from __future__ import annotations

import threading
import time
from dataclasses import dataclass

import numpy as np

from app.seam.snapshot import IkReport, RobotView


@dataclass(frozen=True)
class PickPlaceConfig:
    """Heights above W [m] and the timing of a grasp or release.

    hover_m: where point-and-go takes the tool point. grasp_m: the tool point's height when
    the fingers close (about the middle of a 4–5 cm object). release_m: its height when they
    open over the bin. reached_m: a descent or lift is done within this distance [m].
    settle_s: the fingers' time to close or open [s]. phase_timeout_s: a descent or lift
    that has not arrived after this long [s] goes on anyway (an object in the way).
    """

    hover_m: float = 0.12
    grasp_m: float = 0.02
    release_m: float = 0.05
    reached_m: float = 0.004
    settle_s: float = 0.7
    phase_timeout_s: float = 5.0


@dataclass(frozen=True)
class PickPlaceView:
    """What the HUD shows: ``phase`` ("idle", "grasp: descending", …) and the goal on W."""

    phase: str
    action: str | None
    goal_W: np.ndarray | None


class PickPlacePort:
    """Point-and-go at hover height and pinch-driven grasp / release (module docstring).

    robot: the :class:`RobotAdapter` (deadman, controller). bridge: the physics bridge
    (its ``set_gripper`` moves the fingers). config: heights and timing.
    clock: monotonic time [s].
    """

    def __init__(self, robot, bridge, config: PickPlaceConfig | None = None,
                 clock=time.monotonic) -> None:
        self.robot = robot
        self.bridge = bridge
        self.config = config or PickPlaceConfig()
        self._clock = clock
        self._lock = threading.Lock()
        self._action: str | None = None    # "grasp" / "release" while one runs
        self._phase = "idle"
        self._phase_t = 0.0
        self._xy_W: np.ndarray | None = None
        self._gripper_closed = False
        self._paused: str | None = None

    # -- the gestures (GestureStage wrapper) -----------------------------------------------
    def on_command(self, command) -> None:
        """Watch one frame's gesture command: a FIST stops a running action; the PINCH
        toggle starts a grasp (closing) or a release (opening)."""
        with self._lock:
            if command.stop:
                self._abort("stopped (fist)")
                return
            if command.gripper_toggled and self.robot.enabled and self._action is None:
                self._start("release" if self._gripper_closed else "grasp")

    def new_episode(self) -> None:
        """The scene was reset: forget any action, gripper open."""
        with self._lock:
            self._abort("new episode")
            self._gripper_closed = False

    def pause(self, reason: str) -> None:
        """Hold the robot, whatever the targets, until :meth:`resume` (the scene is being
        rebuilt); ``reason`` is what the page shows."""
        with self._lock:
            self._paused = reason
        self.robot.hold(reason)

    def resume(self) -> None:
        """Follow the targets again after :meth:`pause`."""
        with self._lock:
            self._paused = None

    # -- RobotPort -------------------------------------------------------------------------
    def set_target(self, p_R: np.ndarray, timestamp_s: float) -> IkReport:
        with self._lock:
            paused = self._paused
        if paused is not None:
            self.robot.hold(paused)
            state = self.robot.controller.state
            q = state.ik_q if state.ik_q is not None else state.q
            return IkReport(q=np.asarray(q), error_m=float(state.ik_error_m), reachable=True,
                            clipped=False)
        with self._lock:
            goal = self._action_goal()
            if goal is None:
                p_W = self._workspace.to_workspace(np.asarray(p_R, dtype=np.float64))
                goal = self._workspace.to_robot(np.array([p_W[0], p_W[1],
                                                          self.config.hover_m]))
        return self.robot.set_target(goal, timestamp_s)

    def hold(self, reason: str) -> None:
        with self._lock:
            goal = self._action_goal()
        if goal is None:
            self.robot.hold(reason)
        else:
            self.robot.set_target(goal, self._clock())

    def view(self) -> RobotView:
        return self.robot.view()

    def state(self) -> PickPlaceView:
        """The running action and its phase."""
        with self._lock:
            goal = None if self._xy_W is None else np.array([*self._xy_W, self._height()])
            return PickPlaceView(self._phase, self._action, goal)

    # -- the sequence ------------------------------------------------------------------------
    @property
    def _workspace(self):
        return self.robot.controller.workspace

    def _start(self, action: str) -> None:
        view = self.robot.view()
        point = view.target_R if view.target_R is not None else view.tool_R
        self._xy_W = self._workspace.to_workspace(np.asarray(point))[:2].copy()
        self._action = action
        self._set_phase("descending")

    def _abort(self, why: str) -> None:
        self._action = None
        self._xy_W = None
        self._phase = "idle" if why == "new episode" else f"idle ({why})"

    def _set_phase(self, phase: str) -> None:
        self._phase = f"{self._action}: {phase}" if self._action else phase
        self._phase_t = self._clock()

    def _height(self) -> float:
        c = self.config
        if self._phase.endswith("descending") or self._phase.endswith("closing") \
                or self._phase.endswith("opening"):
            return c.grasp_m if self._action == "grasp" else c.release_m
        return c.hover_m

    def _action_goal(self) -> np.ndarray | None:
        """The action's goal in R [m] now (stepping its phases), or None when idle."""
        if self._action is None or self._xy_W is None:
            return None
        if not self.robot.enabled or self.robot.controller.estop_latch.engaged:
            self._abort("deadman released")
            return None
        c = self.config
        now = self._clock()
        elapsed = now - self._phase_t
        tool_z = self._workspace.to_workspace(np.asarray(self.robot.view().tool_R))[2]
        arrived = abs(tool_z - self._height()) < c.reached_m or elapsed > c.phase_timeout_s
        if self._phase.endswith("descending") and arrived:
            closing = self._action == "grasp"
            self.bridge.set_gripper(closing)
            self._gripper_closed = closing
            self._set_phase("closing" if closing else "opening")
        elif (self._phase.endswith("closing") or self._phase.endswith("opening")) \
                and elapsed > c.settle_s:
            self._set_phase("lifting")
        elif self._phase.endswith("lifting") and arrived:
            xy = self._xy_W
            self._action = None
            self._phase = "idle"
            return self._workspace.to_robot(np.array([xy[0], xy[1], c.hover_m]))
        return self._workspace.to_robot(np.array([self._xy_W[0], self._xy_W[1], self._height()]))


class ObservedGestures:
    """The pipeline's gesture stage, passing every command to ``observer`` first."""

    def __init__(self, stage, observer) -> None:
        self._stage = stage
        self._observer = observer

    def update(self, hands, timestamp_s: float):
        command = self._stage.update(hands, timestamp_s)
        self._observer(command)
        return command

    def reset(self) -> None:
        self._stage.reset()
