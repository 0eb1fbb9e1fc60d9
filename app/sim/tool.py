"""The calibration wizard's simulated tool: PlaCo IK moves it, forward kinematics reads it."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np


class SimTool:
    """:class:`app.robot.tool_links.ToolLink` of the simulated robot: PlaCo IK moves the tool, FK reads it.

    model: an :class:`app.robot.model.RobotModel`. ik: an :class:`app.robot.ik.IKSolver`
    for it. q0: (n,) start joints in [rad] (home by default). on_move: called with the new
    joints (n,) [rad] after every move, so the app can show the arm there.
    max_calls: IK calls per move at most (each call's motion is bounded).
    """

    can_move = True

    def __init__(self, model, ik, q0: np.ndarray | None = None,
                 on_move: Callable[[np.ndarray], None] | None = None, max_calls: int = 30):
        self._model = model
        self._ik = ik
        self.q = np.array(model.home_q if q0 is None else q0, dtype=np.float64)
        self._on_move = on_move
        self._max_calls = max_calls

    def tool_position_R(self) -> np.ndarray:
        return np.asarray(self._model.tool_position(self.q), dtype=np.float64)

    def move_tool_to(self, p_R: np.ndarray) -> np.ndarray:
        target = np.asarray(p_R, dtype=np.float64).reshape(3)
        for _ in range(self._max_calls):
            result = self._ik.solve(target, self.q)
            self.q = result.q
            if result.reached:
                break
        if self._on_move is not None:
            self._on_move(self.q.copy())
        return self.tool_position_R()
