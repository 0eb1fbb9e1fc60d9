"""The robot side of the teleop loop: the deadman and hold policy over the controller, and
the target → command latency.

:class:`RobotAdapter` is the loop's :class:`app.teleop.ports.RobotPort` over
:class:`app.robot.RobotController`; :class:`TimedBridge` times the commands it causes.
"""

from __future__ import annotations

import threading
import time
from collections import deque

import numpy as np

from app.errors import SafetyError
from app.robot import Mode, RobotController
from app.seam.snapshot import IkReport, RobotView


class TimedBridge:
    """Wraps a robot bridge and remembers when the last commands were sent
    (``time.monotonic()`` [s]), so the app can report target → command latency."""

    def __init__(self, bridge, history: int = 16) -> None:
        self._bridge = bridge
        self._sends: deque[float] = deque(maxlen=history)

    def keep_history(self, n: int) -> None:
        """Remember the last ``n`` send times (the benchmark keeps them all)."""
        self._sends = deque(self._sends, maxlen=n)

    def send_times(self) -> list[float]:
        """The remembered send times [s], oldest first."""
        return list(self._sends)

    def first_send_after(self, t_s: float) -> float | None:
        """Time [s] of the first command sent at or after ``t_s``, or None (not yet)."""
        first = None
        for t in reversed(list(self._sends)):  # newest first: only the sends after t_s
            if t < t_s:
                break
            first = t
        return first

    def send(self, q: np.ndarray, qd: np.ndarray) -> None:
        self._bridge.send(q, qd)
        self._sends.append(time.monotonic())

    def __getattr__(self, name: str):
        return getattr(self._bridge, name)


class RobotAdapter:
    """:class:`app.teleop.ports.RobotPort` over :class:`RobotController`, plus the deadman.

    The IK runs in the controller's loop, warm-started every tick; the :class:`IkReport`
    returned by :meth:`set_target` is that loop's newest solution (error, clipping).

    enabled: motion allowed from the start (the deadman is held).

    The worker's :meth:`set_target` and the deadman / :meth:`hold` of the UI and API
    threads run one at a time, so a deadman released while a target is being handed over
    always ends with the target released.
    """

    def __init__(self, controller: RobotController, enabled: bool,
                 bridge: TimedBridge | None = None) -> None:
        self.controller = controller
        self._lock = threading.RLock()
        self._enabled = enabled
        self._reason = "waiting for a target"
        self._bridge = bridge
        self._last_set: float | None = None
        self._send_ms: float | None = None
        self._following = False

    @property
    def enabled(self) -> bool:
        return self._enabled

    def set_enabled(self, enabled: bool) -> None:
        with self._lock:
            self._enabled = enabled
            if not enabled:
                self.hold("deadman released")

    def set_target(self, p_R: np.ndarray, timestamp_s: float) -> IkReport:
        state = self.controller.state
        with self._lock:
            if self._enabled and self.controller.estop_latch.engaged:
                self._enabled = False                # any e-stop drops the deadman
            if not self._enabled:
                self.hold("deadman released: tick 'Enable' to move")
            else:
                try:
                    self._update_send_ms()
                    self.controller.set_target(p_R)
                    self._following = True
                    self._last_set = time.monotonic()
                    self._reason = ""
                except SafetyError as exc:
                    self.hold(str(exc))
        q = state.ik_q if state.ik_q is not None else state.q
        return IkReport(q=np.asarray(q), error_m=float(state.ik_error_m),
                        reachable=bool(state.reached or not np.isfinite(state.ik_error_m)
                                       or state.ik_error_m < 0.01),
                        clipped=bool(state.clipped))

    def hold(self, reason: str) -> None:
        """Stop following the targets this adapter sent. Moves someone else started (the
        calibration wizard's) are left alone; the controller's watchdog still stops them
        when their stream ends."""
        with self._lock:
            self._reason = reason
            if self._following:
                self._following = False
                self.controller.hold()

    def _update_send_ms(self) -> None:
        if self._bridge is None or self._last_set is None:
            return
        sent = self._bridge.first_send_after(self._last_set)
        if sent is not None:
            self._send_ms = (sent - self._last_set) * 1e3

    def view(self) -> RobotView:
        self._update_send_ms()
        s = self.controller.state
        moving = s.mode in (Mode.FOLLOW, Mode.HOME)
        reason = (s.estop_reason or "e-stop") if s.estop else (s.error or self._reason)
        return RobotView(joint_names=s.joint_names, q=s.q, tool_R=s.tool_position,
                         target_R=s.target, enabled=self._enabled, estop=s.estop,
                         holding=not moving, reason=reason,
                         send_ms=self._send_ms)
