"""A fake :class:`app.worker.Clock` for any test folder (``from fake_clock import
FakeClock``; ``tests/`` is on the path, as for ``conftest``)."""

from __future__ import annotations

import threading
import time


class FakeClock:
    """Time [s] that moves only when someone waits on it (a stop still wakes a waiter)."""

    def __init__(self, t0_s: float = 100.0) -> None:
        self.t_s = t0_s
        self._lock = threading.Lock()

    def now(self) -> float:
        with self._lock:
            return self.t_s

    def wait(self, event: threading.Event, timeout_s: float) -> bool:
        if event.is_set():
            return True
        with self._lock:
            self.t_s += max(0.0, timeout_s)
        time.sleep(0.001)  # let the test thread run; no waiting on the clock itself
        return event.is_set()
