"""The simulated robot: its joint state lives in the app and follows the commands exactly."""

from __future__ import annotations

import threading
from dataclasses import dataclass

import numpy as np

from app.robot.bridges.base import BridgeStatus


@dataclass(frozen=True)
class SimBridgeConfig:
    """Settings of :class:`SimBridge`.

    initial_q: (n,) joint positions in [rad] the simulated arm starts at; None starts at
        the controller's home pose.
    """

    initial_q: tuple[float, ...] | None = None


class SimBridge:
    """A perfect simulated arm: the measured state is the last command."""

    name = "sim"
    needs_measured_start = False

    def __init__(self, config: SimBridgeConfig | None = None) -> None:
        self.config = config or SimBridgeConfig()
        self._q = None if self.config.initial_q is None else np.array(self.config.initial_q, float)
        self._publishing = False
        self._sent = 0
        self._lock = threading.Lock()

    def open(self) -> None:
        """Nothing to connect."""

    def close(self) -> None:
        """Nothing to disconnect."""
        self.hold()

    def send(self, q: np.ndarray, qd: np.ndarray) -> None:
        """The simulated arm is at q (n,) [rad] at once."""
        with self._lock:
            self._q = np.array(q, dtype=np.float64)
            self._publishing = True
            self._sent += 1

    def hold(self) -> None:
        """The simulated arm stays where it is."""
        with self._lock:
            self._publishing = False

    def measured_q(self) -> np.ndarray | None:
        """(n,) the simulated joint positions in [rad], None before the first command."""
        with self._lock:
            return None if self._q is None else self._q.copy()

    def status(self) -> BridgeStatus:
        """Always connected."""
        with self._lock:
            return BridgeStatus(self.name, True, self._publishing, self._sent)
