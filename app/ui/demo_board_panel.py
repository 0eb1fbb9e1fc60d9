"""Demo only: a calibration board drawn into the simulated camera image, on request.

So the calibration wizard can be tried without a printed board: "on the table" lays the
board flat with its first inner corner on the far-left corner of the demo's user
workspace (table point (0, 0.35) m); "camera views" holds it in front of the camera at one
of a set of varied poses ("Next view" moves it), for the camera step, while the simulated
operator steps away (no hand). The renderer is
``app.sim.board_render``; this module only chooses poses and adds the overlay.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import viser

from app.geometry.board import Board
from app.sim import DemoSource
from app.sim.board_poses import calibration_poses
from app.sim.board_render import board_overlay
from app.sim.demo_source import Overlay

CHOICES = ("off", "on the table", "camera views")
DEFAULT_BOARD = "chessboard:9x6:25mm"


def table_board_pose(source: DemoSource, origin_table_m: tuple[float, float]) -> np.ndarray:
    """T_camera_board (4, 4) [m] of a board lying on the demo table.

    The board's x runs along the table's x, its y toward the operator (table -y), its z into
    the table; ``origin_table_m`` (x, y) [m] is where its first inner corner lies.
    """
    T_table_board = np.eye(4)
    T_table_board[:3, :3] = np.diag([1.0, -1.0, -1.0])
    T_table_board[:2, 3] = origin_table_m
    return source.rig.T_camera_table @ T_table_board


@dataclass
class DemoBoardHandles:
    """GUI handles of the demo-board controls."""

    board: viser.GuiTextHandle
    mode: viser.GuiDropdownHandle
    next_view: viser.GuiButtonHandle


class DemoBoardPanel:
    """Controls that put a board into the demo image (in the current GUI container)."""

    def __init__(self, server: viser.ViserServer, source: DemoSource) -> None:
        self._source = source
        self._overlay: Overlay | None = None
        self._view = 0
        gui = server.gui
        gui.add_markdown("**Demo camera**: show a calibration board in the simulated image "
                         "to try the wizard without a printed one.")
        self.handles = h = DemoBoardHandles(
            board=gui.add_text("Demo board", initial_value=DEFAULT_BOARD),
            mode=gui.add_dropdown("Board in image", CHOICES, initial_value="off"),
            next_view=gui.add_button("Next view", disabled=True),
        )
        h.mode.on_update(lambda _e: self._apply())
        h.board.on_update(lambda _e: self._apply())
        h.next_view.on_click(lambda _e: self._next())

    def attach(self, source: DemoSource) -> None:
        """Draw into ``source`` from now on (the app switched to a new demo source); the
        board chosen in the panel is put into it."""
        self._source = source
        self._overlay = None  # it belonged to the previous source
        self._apply()

    def _next(self) -> None:
        self._view += 1
        self._apply()

    def _apply(self) -> None:
        h = self.handles
        if self._overlay is not None:
            self._source.remove_overlay(self._overlay)
            self._overlay = None
        h.next_view.disabled = h.mode.value != "camera views"
        self._source.show_hand = h.mode.value != "camera views"
        if h.mode.value == "off":
            return
        board = Board.parse(h.board.value)
        rig = self._source.rig
        if h.mode.value == "on the table":
            T = table_board_pose(self._source, (0.0, rig.workspace_m[1]))
        else:
            poses = calibration_poses(board, rig.K, rig.image_size, n=12)
            T = poses[self._view % len(poses)]
        self._overlay = board_overlay(board, T)
        self._source.add_overlay(self._overlay)
