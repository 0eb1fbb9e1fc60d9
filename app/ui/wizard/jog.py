"""Wizard step 3 made for hands: snap the tool to the chosen marker (where the simulated
master lies) and jog it along W's axes in fixed steps, instead of dragging a small gizmo.

Shown only when the tool can be moved by the app (the simulated arm) and W's place in R is
known (``T_robot_workspace_shown``); a real arm is jogged on its own pendant.
"""

from __future__ import annotations

import numpy as np
import viser

from app.ui.wizard.robot import RobotStep

JOGS = ("−x", "+x", "−y", "+y", "−z", "+z")
"""Jog directions along W's axes (z: W's normal, toward the robot)."""


class JogControls:
    """Snap and jog buttons, placed just under the step's marker choice.

    step: the robot step (its marker choice and its ``move_tool``).
    T_robot_workspace: (4, 4) W → R where the markers lie.
    """

    def __init__(self, server: viser.ViserServer, step: RobotStep,
                 T_robot_workspace: np.ndarray) -> None:
        self._step = step
        self._T = np.asarray(T_robot_workspace, float).reshape(4, 4)
        gui = server.gui
        base = float(step.gui.marker.order)
        with step.gui.folder:
            self.snap = gui.add_button("Snap tool to this marker", order=base + 0.01,
                                       hint="Moves the simulated tool onto the chosen marker")
            self.jog = gui.add_button_group("Jog along W", JOGS, order=base + 0.02)
            self.step_mm = gui.add_number("Jog step [mm]", 10.0, min=0.1, max=100.0,
                                          step=0.1, order=base + 0.03)

        def snap(_event) -> None:
            self.snap_to_marker()

        def jog(event) -> None:
            self.jog_by(JOGS.index(event.target.value))

        self.snap.on_click(snap)
        self.jog.on_click(jog)

    def marker_R(self, index: int) -> np.ndarray:
        """(3,) marker ``index`` (0-based) in R [m]."""
        x, y = self._step.markers_w[index]
        return (self._T @ np.array([x, y, 0.0, 1.0]))[:3]

    def snap_to_marker(self) -> np.ndarray | None:
        """Move the tool onto the chosen marker; returns where it went (R, [m])."""
        return self._step.move_tool(self.marker_R(self._step._marker_index()))

    def jog_by(self, which: int) -> np.ndarray | None:
        """Move the tool one step along ``JOGS[which]``; returns where it went."""
        start = self._step._tool_position_or_none()
        if start is None:
            self._step.message.error("the tool position is unknown; is the robot connected?")
            return None
        axis = self._T[:3, which // 2] * (1.0 if which % 2 else -1.0)
        return self._step.move_tool(start + axis * float(self.step_mm.value) / 1e3)
