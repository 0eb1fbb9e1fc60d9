"""The safety stage before IK: target validation and clipping, watchdog, latched e-stop.

- Targets must be finite (3,) positions in R; anything else raises :class:`SafetyError`.
- Targets are clipped into W's box (rectangle plus margin, stand-off range); the result
  says whether it was clipped.
- The watchdog: motion only while commands are fresh (newer than ``watchdog_timeout_s``).
- The e-stop latches until :meth:`EStop.reset` is called explicitly.
"""

from __future__ import annotations

import math
import threading
from dataclasses import dataclass
from typing import SupportsFloat, SupportsIndex

import numpy as np

from app.checks import Bound, check_ranges
from app.errors import InvalidInputError, SafetyError
from app.robot.workspace import Workspace


@dataclass(frozen=True)
class SafetyConfig:
    """Settings of the safety stage.

    watchdog_timeout_s: commands older than this, in [s], are stale and the robot holds.
    future_tolerance_s: a target stamped later than the controller's clock by more than
        this, in [s], is refused (a future stamp would keep the watchdog fresh).
    """

    watchdog_timeout_s: float = 0.2
    future_tolerance_s: float = 0.05

    def __post_init__(self) -> None:
        time_s = Bound(0.0, finite=True, unit="s")
        check_ranges(self, {"watchdog_timeout_s": time_s, "future_tolerance_s": time_s},
                     InvalidInputError)


def is_finite_time(t_s: object) -> bool:
    """Whether ``t_s`` is a finite number (of seconds); NaN, inf and non-numbers are not."""
    if not isinstance(t_s, (SupportsFloat, SupportsIndex)):
        return False
    try:
        return math.isfinite(t_s)
    except TypeError:
        return False


class Watchdog:
    """Tracks the age of the newest command; stale once older than ``timeout_s`` [s].

    Times are in [s] on one monotonic clock chosen by the caller (``time.monotonic()``).
    A watchdog that was never fed is stale.
    """

    def __init__(self, timeout_s: float = 0.2) -> None:
        if not (is_finite_time(timeout_s) and timeout_s > 0):  # inf would never go stale
            raise InvalidInputError(f"watchdog timeout must be a finite time > 0 [s], "
                                    f"got {timeout_s!r}")
        self.timeout_s = float(timeout_s)
        self._last_s: float | None = None
        self._lock = threading.Lock()

    def feed(self, now_s: float) -> None:
        """Record a fresh command at time ``now_s`` [s].

        Raises InvalidInputError for a time that is not finite (NaN or inf would never go
        stale).
        """
        if not is_finite_time(now_s):
            raise InvalidInputError(f"watchdog time must be a finite time in [s], got {now_s!r}")
        with self._lock:
            self._last_s = now_s

    def clear(self) -> None:
        """Forget the last command (stale until fed again)."""
        with self._lock:
            self._last_s = None

    def age(self, now_s: float) -> float:
        """Seconds since the last command; inf when never fed."""
        with self._lock:
            last = self._last_s
        return float("inf") if last is None else max(0.0, now_s - last)

    def stale(self, now_s: float) -> bool:
        """Whether the newest command is older than the timeout (or there is none)."""
        return self.age(now_s) > self.timeout_s


class EStop:
    """A latched emergency stop: once tripped, it stays engaged until :meth:`reset`."""

    def __init__(self) -> None:
        self._reason: str | None = None
        self._lock = threading.Lock()

    @property
    def engaged(self) -> bool:
        """Whether the e-stop is latched."""
        return self._reason is not None

    @property
    def reason(self) -> str | None:
        """Why it was tripped (the first reason), or None."""
        return self._reason

    def trip(self, reason: str = "e-stop") -> None:
        """Latch the e-stop; later trips keep the first reason."""
        with self._lock:
            if self._reason is None:
                self._reason = reason or "e-stop"

    def reset(self) -> None:
        """Release the e-stop (an explicit operator action)."""
        with self._lock:
            self._reason = None


@dataclass(frozen=True)
class SafeTarget:
    """A target that passed the safety stage.

    position: (3,) the target in R after clipping, [m].
    requested: (3,) the target as asked for, [m].
    clipped: whether ``position`` differs from ``requested``.
    """

    position: np.ndarray
    requested: np.ndarray
    clipped: bool


class SafetyStage:
    """Validates and clips tool targets against the robot workspace W.

    workspace: W, whose box (rectangle plus margin, stand-off range) targets are clipped to.
    """

    def __init__(self, workspace: Workspace) -> None:
        self.workspace = workspace

    def check(self, target_R: object) -> SafeTarget:
        """Validate a tool target (3,) in R, [m], and clip it into W.

        Raises SafetyError for anything that is not three finite numbers.
        """
        try:
            p = np.asarray(target_R, dtype=np.float64)
        except (TypeError, ValueError):
            raise SafetyError(f"target must be three numbers in [m], got {target_R!r}") from None
        if p.shape != (3,):
            raise SafetyError(f"target must have shape (3,) in [m], got shape {p.shape}")
        if not np.all(np.isfinite(p)):
            raise SafetyError(f"target holds NaN or inf: {p.tolist()}; refused")
        clipped_p, clipped = self.workspace.clip(p)
        return SafeTarget(position=clipped_p, requested=p.copy(), clipped=clipped)
