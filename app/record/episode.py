"""The episode model: idle ⇄ recording, with the task, a counter and the elapsed time.

Transitions happen at once under a lock (the page and the API see them immediately);
the files follow in the recorder's writer thread. Each state is an immutable
:class:`EpisodeStatus`.
"""

from __future__ import annotations

import threading
import time
from dataclasses import dataclass, replace

from app.errors import InvalidInputError
from app.security.page_text import checked_text


@dataclass(frozen=True)
class EpisodeStatus:
    """What the page shows about recording.

    recording: an episode is being recorded.
    episode_index: the index the current (or next) episode gets in the dataset.
    task: the current episode's task text ("" when idle).
    started_s: ``time.monotonic()`` [s] when it began (0 when idle).
    frames: frames queued for the current episode.
    saved: episodes saved in this session; discarded: takes thrown away.
    dropped: frames dropped from the recording because the writer fell behind (session).
    failed: episodes lost to a failed write (session; not counted in ``saved``).
    last_error: the writer's last failure, in words ("" when none).
    """

    recording: bool = False
    episode_index: int = 0
    task: str = ""
    started_s: float = 0.0
    frames: int = 0
    saved: int = 0
    discarded: int = 0
    dropped: int = 0
    failed: int = 0
    last_error: str = ""

    def elapsed_s(self, now_s: float | None = None) -> float:
        """Seconds since the episode began [s] (0 when idle)."""
        if not self.recording:
            return 0.0
        return (time.monotonic() if now_s is None else now_s) - self.started_s

    def to_json(self) -> dict:
        return {"recording": self.recording, "episode_index": self.episode_index,
                "task": self.task, "elapsed_s": round(self.elapsed_s(), 3),
                "frames": self.frames, "saved": self.saved, "discarded": self.discarded,
                "dropped": self.dropped, "failed": self.failed,
                "last_error": self.last_error}


MAX_TASK_CHARS = 500


class EpisodeModel:
    """Holds the current :class:`EpisodeStatus` and moves it between states.

    first_index: the index of the next episode (the dataset's episode count).
    """

    def __init__(self, first_index: int = 0) -> None:
        self._lock = threading.Lock()
        self._status = EpisodeStatus(episode_index=first_index)

    @property
    def status(self) -> EpisodeStatus:
        with self._lock:
            return self._status

    def start(self, task: str, now_s: float | None = None) -> EpisodeStatus:
        """Begin an episode of ``task``; refused while one is being recorded."""
        if isinstance(task, str) and not task.strip():
            raise InvalidInputError("an episode needs a task: type what you demonstrate "
                                    "(e.g. 'pick the red cube')")
        text = checked_text(task, "task", MAX_TASK_CHARS)
        with self._lock:
            if self._status.recording:
                raise InvalidInputError("an episode is already being recorded; "
                                        "stop & save or discard it first")
            self._status = replace(self._status, recording=True, task=text, frames=0,
                                   started_s=time.monotonic() if now_s is None else now_s)
            return self._status

    def stop(self) -> EpisodeStatus:
        """End the episode and keep it (an episode without frames is not kept)."""
        with self._lock:
            s = self._require_recording("stop")
            kept = s.frames > 0
            self._status = replace(s, recording=False, task="", started_s=0.0, frames=0,
                                   episode_index=s.episode_index + kept, saved=s.saved + kept)
            return self._status

    def discard(self) -> EpisodeStatus:
        """End the episode and throw it away."""
        with self._lock:
            s = self._require_recording("discard")
            self._status = replace(s, recording=False, task="", started_s=0.0, frames=0,
                                   discarded=s.discarded + 1)
            return self._status

    def count_frame(self) -> None:
        with self._lock:
            self._status = replace(self._status, frames=self._status.frames + 1)

    def count_drop(self) -> None:
        with self._lock:
            self._status = replace(self._status, dropped=self._status.dropped + 1)

    def set_error(self, message: str) -> None:
        with self._lock:
            self._status = replace(self._status, last_error=message)

    def failed(self, message: str, next_index: int, was_saved: bool,
               ends_recording: bool) -> EpisodeStatus:
        """An episode was lost to a failed write: say so, count it (out of ``saved`` when
        ``was_saved``: its Stop & save had counted it), give the next episode index
        ``next_index`` (the dataset's), and end the episode being recorded when
        ``ends_recording`` (it is the lost one)."""
        with self._lock:
            s = self._status
            s = replace(s, last_error=message, failed=s.failed + 1, episode_index=next_index,
                        saved=s.saved - 1 if was_saved and s.saved > 0 else s.saved)
            if ends_recording and s.recording:
                s = replace(s, recording=False, task="", started_s=0.0, frames=0)
            self._status = s
            return s

    def _require_recording(self, what: str) -> EpisodeStatus:
        if not self._status.recording:
            raise InvalidInputError(f"nothing to {what}: no episode is being recorded")
        return self._status
