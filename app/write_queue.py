"""A bounded write queue, handled in order on an :class:`app.worker.Worker` thread;
feeding it never blocks. The episode recorder (``app.record``) and the ``--record DIR``
frame recorder (``app.sources``) write through it.

Frames beyond ``max_frames`` waiting are refused (and counted by the caller); control
items (begin, save, discard, close, a drain marker) are never refused and run in order with
the frames queued before them.
"""

from __future__ import annotations

import threading
from collections import deque
from collections.abc import Callable
from typing import Any

from app.worker import Worker


class WriteQueue:
    """Runs ``handle(item)`` for each queued item on its own worker thread.

    handle: called on the worker thread, in order; an exception is passed to ``on_error``
        and the queue goes on with the next item.
    max_frames: frames waiting at most; more are refused by :meth:`offer`.
    name: the worker thread's name.
    """

    def __init__(self, handle: Callable[[Any], None], on_error: Callable[[Exception], None],
                 max_frames: int = 64, name: str = "recorder") -> None:
        self._handle = handle
        self._max_frames = max_frames
        self._items: deque[tuple[bool, Any]] = deque()
        self._frames = 0
        self._cond = threading.Condition()
        self._closed = False
        self._worker = Worker(name, self._step, on_error=on_error)
        self._worker.start()

    @property
    def waiting_frames(self) -> int:
        """Frames queued and not yet handled."""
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
        """Wait up to ``timeout_s`` [s] until everything queued so far is handled; False on
        timeout."""
        done = threading.Event()
        self.control(done)
        return done.wait(timeout_s)

    def close(self, timeout_s: float = 30.0) -> None:
        """Handle what is queued, then end the worker (waiting up to ``timeout_s`` [s])."""
        with self._cond:
            self._closed = True
            self._cond.notify()
        self._worker.join(timeout_s)

    def _step(self) -> None:
        """One item: wait for it, handle it (the worker runs this again at once)."""
        with self._cond:
            while not self._items and not self._closed:
                self._cond.wait()
            if not self._items:
                self._worker.request_stop()
                return
            is_frame, item = self._items.popleft()
            if is_frame:
                self._frames -= 1
        if isinstance(item, threading.Event):
            item.set()
            return
        self._handle(item)
