"""On the demo source, the wizard's steps put the calibration board into the simulated
image themselves: step 1 holds it up to the camera (and moves it to the next pose), step
2 lays it on the table. The switches sit right above the step's Capture / Detect button
and the board is the one step 1 is set to, so what is drawn is what the step looks for.
Leaving a step takes its board away (the operator's hand comes back for steps 3 and 4).
"""

from __future__ import annotations

from collections.abc import Callable

import viser

from app.geometry.board import Board
from app.ui.wizard.camera import CameraStep
from app.ui.wizard.demo_board import DemoBoard
from app.ui.wizard.plane import PlaneStep


class DemoBoardSwitches:
    """The demo board's switches inside steps 1 and 2 (built in their folders).

    demo: what draws the board; board: the board step 1 is set to.
    """

    def __init__(self, server: viser.ViserServer, demo: DemoBoard, camera: CameraStep,
                 plane: PlaneStep, board: Callable[[], Board | None]) -> None:
        self._demo = demo
        self._board = board
        gui = server.gui
        with camera.gui.folder:
            base = float(camera.gui.capture.order)
            self.held = gui.add_checkbox(
                "Demo: hold the board up to the camera", False, order=base - 0.02,
                hint="The demo has no printed board: draw one into the simulated image, "
                     "at varied poses, while the simulated operator steps away")
            self.next_view = gui.add_button("Demo: next board pose", order=base - 0.01,
                                            disabled=True,
                                            hint="Move the drawn board; capture each pose")
        with plane.gui.folder:
            self.on_table = gui.add_checkbox(
                "Demo: lay the board on the table", False,
                order=float(plane.gui.detect.order) - 0.01,
                hint="Draw the board flat on the simulated table, at the workspace's far "
                     "corner")
        self.held.on_update(lambda _e: self._apply())
        self.on_table.on_update(lambda _e: self._apply())
        self.next_view.on_click(lambda _e: self._demo.next_view())

    def _apply(self) -> None:
        mode = ("camera views" if self.held.value else
                "on the table" if self.on_table.value else "off")
        if mode != self._demo.mode or self._board() != self._demo.board:
            self._demo.show(mode, self._board())
        self.next_view.disabled = mode != "camera views"

    def enter(self, step: int) -> None:
        """Step ``step`` (0 Camera … 3 Save) opens: the other steps' board goes away."""
        if step != 0 and self.held.value:
            self.held.value = False  # type: ignore[misc]  # viser's handle types hide the value setter
        if step != 1 and self.on_table.value:
            self.on_table.value = False  # type: ignore[misc]  # viser's handle types hide the value setter
        self._apply()
