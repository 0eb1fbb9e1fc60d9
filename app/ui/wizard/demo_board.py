"""Demo only: a calibration board drawn into the simulated camera image, on request.

So the calibration wizard can be tried without a printed board: "on the table" lays the
board flat with its first inner corner on the far-left corner of the demo's user
workspace (table point (0, 0.35) m), for the table step; "camera views" holds it in front
of the camera at one of a set of varied poses (``next_view`` moves it), for the camera
step, while the simulated operator steps away (no hand). The renderer is
``app.sim.board_render``; this module only chooses poses and adds the overlay.
"""

from __future__ import annotations

import numpy as np

from app.geometry.board import Board
from app.sim import DemoSource
from app.sim.board_poses import calibration_poses
from app.sim.board_render import board_overlay
from app.sim.demo_source import Overlay

CHOICES = ("off", "on the table", "camera views")


def table_board_pose(source: DemoSource, origin_table_m: tuple[float, float]) -> np.ndarray:
    """T_camera_board (4, 4) [m] of a board lying on the demo table.

    The board's x runs along the table's x, its y toward the operator (table -y), its z into
    the table; ``origin_table_m`` (x, y) [m] is where its first inner corner lies.
    """
    T_table_board = np.eye(4)
    T_table_board[:3, :3] = np.diag([1.0, -1.0, -1.0])
    T_table_board[:2, 3] = origin_table_m
    return source.rig.T_camera_table @ T_table_board


class DemoBoard:
    """Puts a board into the demo image, or takes it away; the wizard's steps hold the
    switches (``app.ui.wizard.demo``).

    source: the demo source drawn into.
    """

    def __init__(self, source: DemoSource) -> None:
        self._source = source
        self._overlay: Overlay | None = None
        self._view = 0
        self.mode = "off"
        self.board: Board | None = None

    def attach(self, source: DemoSource) -> None:
        """Draw into ``source`` from now on (the app switched to a new demo source); the
        board shown now is put into it."""
        self._source = source
        self._overlay = None  # it belonged to the previous source
        self.show(self.mode, self.board)

    def next_view(self) -> None:
        """Hold the board at the next of the "camera views" poses."""
        self._view += 1
        self.show(self.mode, self.board)

    def show(self, mode: str, board: Board | None) -> None:
        """Show ``board`` as ``mode`` (one of ``CHOICES``; "off" or no board: none). While
        it is held up to the camera the simulated operator steps away."""
        if mode not in CHOICES:
            raise ValueError(f"demo board mode {mode!r} is not one of {CHOICES}")
        self.mode, self.board = mode, board
        shown: Overlay | None = None
        if mode != "off" and board is not None:
            rig = self._source.rig
            if mode == "on the table":
                T = table_board_pose(self._source, (0.0, rig.workspace_m[1]))
            else:
                poses = calibration_poses(board, rig.K, rig.image_size, n=12)
                T = poses[self._view % len(poses)]
            shown = board_overlay(board, T)
        # built first, then swapped in one step: no frame in between lacks the board
        self._source.replace_overlay(self._overlay, shown)
        self._overlay = shown
        self._source.show_hand = mode != "camera views"
