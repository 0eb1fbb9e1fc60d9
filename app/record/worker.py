"""A writer thread behind a bounded queue that never blocks whoever feeds it.

Frames beyond ``max_frames`` waiting are dropped (and counted by the caller's callback);
control items (start, stop, discard, close) are never dropped and run in order with the
frames queued before them.
"""

from __future__ import annotations

import threading
from collections import deque
from collections.abc import Callable
from typing import Any


class BoundedWorker:
    """Runs ``handle(item)`` for each item in its own thread.

    handle: called in the worker thread, in order; an exception is passed to ``on_error``
        and the worker goes on.
    max_frames: frames waiting at most; more are refused by :meth:`offer`.
    """

    def __init__(self, handle: Callable[[Any], None], on_error: Callable[[Exception], None],
                 max_frames: int = 64, name: str = "recorder") -> None:
        self._handle = handle
        self._on_error = on_error
        self._max_frames = max_frames
        self._items: deque[tuple[bool, Any]] = deque()
        self._frames = 0
        self._cond = threading.Condition()
        self._closed = False
        self._thread = threading.Thread(target=self._run, name=name, daemon=True)
        self._thread.start()

    @property
    def waiting_frames(self) -> int:
        with self._cond:
            return self._frames

    def offer(self, frame_item: Any) -> bool:
        """Queue a frame unless ``max_frames`` wait already; never blocks (beyond the lock)."""
        with self._cond:
            if self._closed or self._frames >= self._max_frames:
                return False
            self._items.append((True, frame_item))
            self._frames += 1
            self._cond.notify()
            return True

    def control(self, item: Any) -> None:
        """Queue a control item after everything queued so far."""
        with self._cond:
            self._items.append((False, item))
            self._cond.notify()

    def drain(self, timeout_s: float = 10.0) -> bool:
        """Wait until everything queued so far is handled; False on timeout."""
        done = threading.Event()
        self.control(done)
        return done.wait(timeout_s)

    def close(self, timeout_s: float = 30.0) -> None:
        """Handle what is queued, then stop the thread."""
        with self._cond:
            self._closed = True
            self._cond.notify()
        self._thread.join(timeout_s)

    def _run(self) -> None:
        while True:
            with self._cond:
                while not self._items and not self._closed:
                    self._cond.wait()
                if not self._items:
                    return
                is_frame, item = self._items.popleft()
                if is_frame:
                    self._frames -= 1
            if isinstance(item, threading.Event):
                item.set()
                continue
            try:
                self._handle(item)
            except Exception as exc:  # noqa: BLE001 - reported, the worker goes on
                self._on_error(exc)
