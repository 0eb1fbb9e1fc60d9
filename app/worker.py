"""One worker primitive for the app's own threads: start, stop, join, a rate, error
reporting and an injectable clock.

A :class:`Worker` runs ``step()`` on its own daemon thread until stopped: paced at
``period_s`` (a missed period is not caught up: after falling more than one period behind,
the schedule restarts from now), or, with ``period_s=None``, again as soon as it returns
(a step that blocks or loops by itself). An exception in a step goes to ``on_error`` and
the loop goes on (an ``on_error`` that raises too is logged, and the loop still goes on);
without ``on_error`` it is logged once per distinct message. Time is
read and waited through a :class:`Clock`, so tests can drive a worker without sleeping.
"""

from __future__ import annotations

import logging
import threading
import time
from collections.abc import Callable
from typing import Protocol

from app.errors import ConfigError

_log = logging.getLogger(__name__)


class Clock(Protocol):
    """Where a worker reads the time and waits."""

    def now(self) -> float:
        """Monotonic time in [s]."""
        ...

    def wait(self, event: threading.Event, timeout_s: float) -> bool:
        """Wait up to ``timeout_s`` [s] (≥ 0) for ``event``; True when it is set."""
        ...


class MonotonicClock:
    """The real clock: ``time.monotonic()`` and ``Event.wait``."""

    def now(self) -> float:
        return time.monotonic()

    def wait(self, event: threading.Event, timeout_s: float) -> bool:
        return event.wait(max(0.0, timeout_s))


class Worker:
    """A named thread that runs ``step`` until :meth:`stop`.

    name: the thread's name. step: one unit of work (no arguments).
    period_s: pace between step starts in [s], or None (run again at once).
    on_error: called with the exception when a step raises; the loop goes on.
    clock: time source for pacing and :meth:`wait` (``MonotonicClock`` by default).
    on_exit: called on the worker's own thread when its loop ends, to free what is bound to
        that thread (an OpenGL context); an exception in it is logged.
    """

    def __init__(self, name: str, step: Callable[[], object], *, period_s: float | None = None,
                 on_error: Callable[[Exception], None] | None = None,
                 clock: Clock | None = None,
                 on_exit: Callable[[], object] | None = None) -> None:
        if period_s is not None and not period_s > 0:
            raise ConfigError(f"worker {name!r}: period_s must be > 0 [s], got {period_s}; "
                              "check the rate it was given [Hz]")
        self.name = name
        self.clock: Clock = clock if clock is not None else MonotonicClock()
        self._step = step
        self._period_s = period_s
        self._on_error = on_error
        self._on_exit = on_exit
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self._last_logged = ""

    @property
    def running(self) -> bool:
        """True while the thread is alive."""
        return self._thread is not None and self._thread.is_alive()

    @property
    def stopping(self) -> bool:
        """True once :meth:`stop` was called (a looping step should return)."""
        return self._stop.is_set()

    def start(self) -> None:
        """Start the thread (again, after a :meth:`stop`)."""
        self._stop.clear()
        self._thread = threading.Thread(target=self._loop, name=self.name, daemon=True)
        self._thread.start()

    def stop(self, timeout_s: float = 5.0) -> None:
        """Ask the loop to end and wait up to ``timeout_s`` [s] for the thread."""
        self.request_stop()
        self.join(timeout_s)

    def request_stop(self) -> None:
        """Ask the loop to end without waiting (wake what the step waits on, then join)."""
        self._stop.set()

    def join(self, timeout_s: float | None = None) -> None:
        """Wait for the thread to end (up to ``timeout_s`` [s])."""
        if self._thread is not None and self._thread is not threading.current_thread():
            self._thread.join(timeout_s)

    def wait(self, timeout_s: float) -> bool:
        """Sleep up to ``timeout_s`` [s] on the worker's clock; True when stopped meanwhile."""
        return self.clock.wait(self._stop, max(0.0, timeout_s))

    def _loop(self) -> None:
        try:
            self._run()
        finally:
            if self._on_exit is not None:
                try:
                    self._on_exit()
                except Exception as exc:  # noqa: BLE001 - the thread ends either way
                    _log.error("worker %s: on_exit failed: %s: %s", self.name,
                               type(exc).__name__, exc, exc_info=exc)

    def _run(self) -> None:
        period = self._period_s
        next_t = self.clock.now()
        while not self._stop.is_set():
            try:
                self._step()
            except Exception as exc:  # noqa: BLE001 - reported, and the loop goes on
                self._report(exc)
            if period is None:
                continue
            next_t += period
            delay = next_t - self.clock.now()
            if delay < -period:
                next_t = self.clock.now()
            self.wait(delay)

    def _report(self, exc: Exception) -> None:
        if self._on_error is not None:
            try:
                self._on_error(exc)
                return
            except Exception as again:  # noqa: BLE001 - a failing handler never ends the loop
                _log.error("worker %s: on_error failed on %s: %s", self.name,
                           type(exc).__name__, again, exc_info=again)
        message = f"{type(exc).__name__}: {exc}"
        if message != self._last_logged:
            self._last_logged = message
            _log.error("worker %s: step failed: %s", self.name, message, exc_info=exc)


def join_the_rest(timeout_s: float) -> list[str]:
    """Wait up to ``timeout_s`` [s] in all for the daemon threads still running besides
    the caller (a worker whose :meth:`Worker.stop` timed out on a busy machine); returns
    the names of those still alive then. The interpreter does not wait for daemon threads:
    one still inside native code when it shuts down aborts the process ("FATAL: exception
    not rethrown"), so a program that ends after stopping its workers asks this first."""
    deadline = time.monotonic() + max(0.0, timeout_s)
    me = threading.current_thread()
    for thread in threading.enumerate():
        if thread is not me and thread.daemon:
            thread.join(max(0.0, deadline - time.monotonic()))
    return [t.name for t in threading.enumerate() if t is not me and t.daemon and t.is_alive()]
