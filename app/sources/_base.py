"""The frame-source contract: a capture thread that keeps only the newest frame.

A source owns one capture thread (or is fed by a server thread). It never queues: a new
frame replaces the one not yet taken (latest-frame-wins), so a slow pipeline works on the
freshest image and skips the rest.
"""

from __future__ import annotations

import abc
import threading
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace
from pathlib import Path

import cv2

from app.errors import InvalidInputError
from app.images import check_image
from app.types import Frame, Hand
from app.worker import Clock, MonotonicClock


@dataclass(frozen=True)
class ScriptedFrame(Frame):
    """A frame that carries its own hands, as the demo's simulated operator makes them.

    hands: the scripted hands drawn in ``image_bgr``; the pipeline uses them instead of the
        HandTracker (a drawn skeleton is not a photo of a hand, so the neural network would
        not find it). Real sources never produce this type.
    """

    hands: tuple[Hand, ...] = ()


@dataclass(frozen=True)
class SourceStats:
    """Counters of a source since it started.

    frames: frames accepted.
    dropped: frames dropped because they were corrupt, empty or of a wrong size.
    replaced: accepted frames that were replaced by a newer one before anyone took them.
    status: ``starting``, ``live``, ``reopening`` (a camera vanished; retrying with
        back-off), ``waiting`` (a push source with no client yet), ``ended`` or ``stopped``.
    last_error: the most recent problem, in words ("" when none).
    reopen_attempts: attempts made to reopen a vanished camera.
    """

    frames: int = 0
    dropped: int = 0
    replaced: int = 0
    status: str = "starting"
    last_error: str = ""
    reopen_attempts: int = 0


class LatestFrameSlot:
    """One slot holding the newest frame; readers wait for a frame newer than theirs."""

    def __init__(self) -> None:
        self._cond = threading.Condition()
        self._frame: Frame | None = None
        self._taken = True
        self._closed = False
        self._waiting = 0

    def put(self, frame: Frame) -> bool:
        """Store ``frame``; returns True when it replaced a frame nobody had taken."""
        with self._cond:
            replaced = not self._taken
            self._frame = frame
            self._taken = False
            self._cond.notify_all()
            return replaced

    def latest(self) -> Frame | None:
        """The newest frame, without waiting (None before the first)."""
        with self._cond:
            return self._frame

    def wait_newer(self, after_index: int, timeout_s: float) -> Frame | None:
        """The newest frame with ``index > after_index``, waiting up to ``timeout_s`` [s]
        (not at all once the slot is closed)."""
        deadline = time.monotonic() + timeout_s
        with self._cond:
            self._waiting += 1
            self._cond.notify_all()  # a source that publishes on demand may go
            try:
                while self._frame is None or self._frame.index <= after_index:
                    remaining = deadline - time.monotonic()
                    if remaining <= 0.0 or self._closed:
                        return None
                    self._cond.wait(remaining)
                self._taken = True
                return self._frame
            finally:
                self._waiting -= 1

    def wait_for_reader(self) -> bool:
        """Block until a reader waits in :meth:`wait_newer` and the last frame put was
        taken (a source that publishes on demand then makes the next frame); False once
        the slot is closed."""
        with self._cond:
            while not (self._taken and self._waiting > 0):
                if self._closed:
                    return False
                self._cond.wait()
            return not self._closed

    def close(self) -> None:
        """No more frames will come: wake the waiters (they get None unless a newer frame
        is there already)."""
        with self._cond:
            self._closed = True
            self._cond.notify_all()


class FrameSource(abc.ABC):
    """Base of every source: a name, a newest-frame slot, counters, start and stop.

    Subclasses call :meth:`_publish` with each new image and :meth:`_drop` for each bad one.
    """

    is_demo: bool = False
    """True for the simulated operator; the UI then says plainly that it is a demo."""

    def __init__(self, name: str) -> None:
        self.name = name
        self._slot = LatestFrameSlot()
        self._stats = SourceStats()
        self._stats_lock = threading.Lock()
        self._next_index = 0
        self._stop = threading.Event()

    @abc.abstractmethod
    def start(self) -> None:
        """Begin delivering frames (returns at once)."""

    def stop(self) -> None:
        """Stop delivering frames and release the device; idempotent. A reader waiting in
        :meth:`wait_newer` returns at once."""
        self._stop.set()
        self._slot.close()
        self._set_status("stopped")

    def latest(self) -> Frame | None:
        """The newest frame, or None before the first."""
        return self._slot.latest()

    def wait_newer(self, after_index: int, timeout_s: float) -> Frame | None:
        """The newest frame with ``index > after_index``; None after ``timeout_s`` [s]."""
        return self._slot.wait_newer(after_index, timeout_s)

    @property
    def stats(self) -> SourceStats:
        """The counters now (an immutable snapshot)."""
        with self._stats_lock:
            return self._stats

    def _make_frame(self, image_bgr, timestamp_s: float | None = None, **extra) -> Frame:
        cls = ScriptedFrame if "hands" in extra else Frame
        ts = time.monotonic() if timestamp_s is None else timestamp_s
        with self._stats_lock:
            index = self._next_index
            self._next_index += 1
        return cls(image_bgr=image_bgr, timestamp_s=ts, index=index, source=self.name, **extra)

    def _publish(self, frame: Frame) -> None:
        replaced = self._slot.put(frame)
        with self._stats_lock:
            st = self._stats
            self._stats = replace(st, frames=st.frames + 1, replaced=st.replaced + int(replaced),
                                  status="live")

    def _drop(self, reason: str) -> None:
        with self._stats_lock:
            self._stats = replace(self._stats, dropped=self._stats.dropped + 1,
                                  last_error=reason)

    def _set_status(self, status: str, error: str | None = None) -> None:
        with self._stats_lock:
            error = self._stats.last_error if error is None else error
            self._stats = replace(self._stats, status=status, last_error=error)

    def _count_reopen(self) -> None:
        with self._stats_lock:
            self._stats = replace(self._stats,
                                  reopen_attempts=self._stats.reopen_attempts + 1)


class ThreadedSource(FrameSource):
    """A source whose frames come from its own capture thread, which runs :meth:`_run`.

    clock: where recorded timing is paced (:meth:`_play_at_recorded_gaps`);
        ``MonotonicClock`` by default, a fake one in tests.
    every_frame: publish each frame only when a reader asks for one and took the last
        (:meth:`_next_turn`): no pacing and none replaced (``SourceConfig.every_frame``).
    """

    def __init__(self, name: str, clock: Clock | None = None, every_frame: bool = False) -> None:
        super().__init__(name)
        self._thread: threading.Thread | None = None
        self._clock: Clock = clock if clock is not None else MonotonicClock()
        self._every_frame = every_frame

    def start(self) -> None:
        self._thread = threading.Thread(target=self._run, name=f"capture[{self.name}]",
                                        daemon=True)
        self._thread.start()

    def stop(self) -> None:
        super().stop()
        if self._thread is not None:
            self._thread.join(timeout=2.0)

    @abc.abstractmethod
    def _run(self) -> None:
        """The capture loop; returns when ``self._stop`` is set."""

    def _play_at_recorded_gaps(self, times_s: Sequence[float],
                               publish: Callable[[int], object], loop: bool) -> None:
        """Call ``publish(i)`` for each recorded entry at ``times_s[i] - times_s[0]`` [s]
        after the pass began (recorded capture times in [s]; with ``every_frame``, each
        when a reader asks for it instead); again from the first entry
        when ``loop``, else the status becomes ``ended``. Returns when the source stops."""
        while not self._stop.is_set():
            start_s = self._clock.now()
            for i, t_s in enumerate(times_s):
                if not self._next_turn(start_s + (t_s - times_s[0]) - self._clock.now()):
                    return
                publish(i)
            if not loop:
                self._set_status("ended")
                return

    def _next_turn(self, delay_s: float) -> bool:
        """Wait until the next frame may be published: ``delay_s`` [s] on the clock, or,
        with ``every_frame``, until a reader asks for a frame. False when the source
        stopped meanwhile."""
        if self._every_frame:
            return self._slot.wait_for_reader() and not self._stop.is_set()
        return not self._clock.wait(self._stop, delay_s)

    def _publish_file(self, path: Path, max_width: int, max_height: int) -> bool:
        """Read an image file and publish it (:meth:`_publish_checked`); returns whether it
        was published."""
        return self._publish_checked(cv2.imread(str(path), cv2.IMREAD_COLOR), "image file",
                                     path.name, max_width, max_height)

    def _publish_checked(self, image, what: str, where: str, max_width: int,
                         max_height: int) -> bool:
        """Publish a decoded image stamped with the clock's time, or drop and count it
        (reason "<where>: …") when it is None or its size is outside 32 px … ``max_width``
        × ``max_height`` [px]. what: the kind of image, for the message. Returns whether it
        was published."""
        try:
            image = check_image(image, what, max_width, max_height)
        except InvalidInputError as exc:
            self._drop(f"{where}: {exc}")
            return False
        self._publish(self._make_frame(image, self._clock.now()))
        return True
