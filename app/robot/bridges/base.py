"""What every robot bridge offers the control loop."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import numpy as np


@dataclass(frozen=True)
class BridgeStatus:
    """A bridge's condition, for the UI.

    name: "sim" or "ros".
    connected: whether commands can reach the robot now.
    publishing: whether the bridge is sending commands (false while holding).
    commands_sent: joint commands sent since the bridge was opened.
    error: the last link problem, or None.
    """

    name: str
    connected: bool
    publishing: bool
    commands_sent: int = 0
    error: str | None = None


class RobotBridge(Protocol):
    """The link from the control loop to a robot (simulated or real).

    Joint vectors are (n,) in [rad] in the robot.yaml's ``joint_names`` order.
    """

    name: str
    needs_measured_start: bool
    """True for a real robot: motion starts only from its measured joints (never from a
    guess), so the first command cannot jump."""

    def open(self) -> None:
        """Connect (may return before the link is up; see ``status().connected``)."""

    def close(self) -> None:
        """Disconnect and stop every background activity."""

    def send(self, q: np.ndarray, qd: np.ndarray) -> None:
        """Command joint positions q (n,) [rad] with velocities qd (n,) [rad/s]."""

    def hold(self) -> None:
        """Stop commanding: the robot holds where it is (its own timeout for a real one)."""

    def measured_q(self) -> np.ndarray | None:
        """(n,) the robot's latest measured joint positions in [rad], or None if unknown."""

    def status(self) -> BridgeStatus:
        """The bridge's condition now."""
