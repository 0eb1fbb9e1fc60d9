"""How the calibration wizard reaches a robot's tool: read where it is, and move it.

:class:`ToolLink` is what the wizard's robot step needs; :class:`ControllerTool` moves the
app's arm through its running controller, :class:`JointStateTool` reads a real arm jogged by
hand. The simulated tool with its own IK is :class:`app.sim.tool.SimTool`.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import Protocol

import numpy as np

from app.errors import CalibrationError


class ToolLink(Protocol):
    """What the step needs of a robot: where its tool is, and (sim only) moving it."""

    can_move: bool
    """True when :meth:`move_tool_to` works (the simulated robot)."""

    def tool_position_R(self) -> np.ndarray:
        """(3,) tool point in R, [m], from the current joint state."""
        ...

    def move_tool_to(self, p_R: np.ndarray) -> np.ndarray:
        """Drive the tool toward ``p_R`` (3,) [m]; returns where it got, (3,) [m]."""
        ...


class ControllerTool:
    """:class:`ToolLink` through the app's running :class:`app.robot.RobotController`.

    The move goes through the controller's safety stage (targets clipped to its W),
    motion limits and tool speed cap, so the arm shown in the app moves as it would under
    teleoperation. The target is re-sent every ``poll_s`` [s] to keep the watchdog fed
    until the tool is within ``tolerance_m`` [m] of it or ``timeout_s`` [s] pass; then the
    controller holds. Meant for the simulated arm: a real one is
    jogged by hand and read with :class:`JointStateTool`.
    """

    can_move = True

    def __init__(self, controller, *, timeout_s: float = 10.0, poll_s: float = 0.02,
                 tolerance_m: float = 5e-4) -> None:
        self._controller = controller
        self._timeout_s = timeout_s
        self._poll_s = poll_s
        self._tolerance_m = tolerance_m

    def tool_position_R(self) -> np.ndarray:
        return np.asarray(self._controller.state.tool_position, dtype=np.float64).copy()

    def move_tool_to(self, p_R: np.ndarray) -> np.ndarray:
        target = np.asarray(p_R, dtype=np.float64).reshape(3)
        deadline = time.monotonic() + self._timeout_s
        try:
            while time.monotonic() < deadline:
                self._controller.set_target(target)
                state = self._controller.state
                if self._arrived(state, target):
                    break
                time.sleep(self._poll_s)
        finally:
            self._controller.hold()
        return self.tool_position_R()

    def _arrived(self, state, target: np.ndarray) -> bool:
        """Whether ``state`` was made for this request (not an earlier target the arm may be
        resting at) and the tool rests at its goal (the request, clipped by the safety stage)."""
        if state.requested_target is None or state.target is None:
            return False
        if not np.allclose(state.requested_target, target, atol=1e-9):
            return False
        return bool(state.at_rest
                    and np.linalg.norm(state.tool_position - state.target) < self._tolerance_m)


class JointStateTool:
    """:class:`ToolLink` of a real robot: joint state (from its bridge) + forward kinematics.

    model: an :class:`app.robot.model.RobotModel`. get_q: returns the latest measured
    joints (n,) in [rad], or None when no joint state has arrived.
    """

    can_move = False

    def __init__(self, model, get_q: Callable[[], np.ndarray | None]):
        self._model = model
        self._get_q = get_q

    def tool_position_R(self) -> np.ndarray:
        q = self._get_q()
        if q is None:
            raise CalibrationError("no joint state from the robot yet; check the connection")
        return np.asarray(self._model.tool_position(np.asarray(q, dtype=np.float64)))

    def move_tool_to(self, p_R: np.ndarray) -> np.ndarray:
        raise CalibrationError("a real robot is moved by jogging it, not from here")


class PausingTool:
    """A :class:`ToolLink` that pauses teleoperation before each move it makes.

    inner: the tool that moves the arm (``ControllerTool``); pause: called first.
    """

    can_move = True

    def __init__(self, inner, pause) -> None:
        self._inner = inner
        self._pause = pause

    def tool_position_R(self) -> np.ndarray:
        return self._inner.tool_position_R()

    def move_tool_to(self, p_R: np.ndarray) -> np.ndarray:
        self._pause()
        return self._inner.move_tool_to(p_R)
