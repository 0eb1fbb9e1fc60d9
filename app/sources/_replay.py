"""``replay:DIR``: a session written by :class:`FrameRecorder`, played at its own timing.

A recording is a folder of JPEG frames plus ``frames.jsonl``, one line per frame:
``{"file": "000042.jpg", "t_s": 12.345, "index": 42, "source": "camera:0"}`` (``t_s`` the
capture time in [s] on the recording machine's monotonic clock). The recorder also writes
``state.jsonl``, what the app made of each frame (``StateSnapshot.to_json``), so a replay
can be compared with the original run.
"""

from __future__ import annotations

import json
from pathlib import Path

import cv2

from app.config import SourceConfig
from app.errors import SourceError
from app.sources._base import ThreadedSource
from app.types import Frame
from app.worker import Clock
from app.write_queue import WriteQueue

INDEX_FILE = "frames.jsonl"
STATE_FILE = "state.jsonl"


class ReplaySource(ThreadedSource):
    """Plays a recording with the recorded gaps between frames (looping when asked), or
    with ``config.every_frame`` each frame as the pipeline asks for it.

    folder: a folder written by :class:`FrameRecorder`.
    clock: paces the recorded gaps (the real clock by default).
    """

    def __init__(self, folder: Path, config: SourceConfig, clock: Clock | None = None) -> None:
        super().__init__(f"replay:{folder}", clock, config.every_frame)
        index = folder / INDEX_FILE
        if not index.is_file():
            raise SourceError(f"replay source: {index} not found (record a session with "
                              "'handsfree serve --record DIR')")
        self._entries: list[tuple[Path, float]] = []
        for n, line in enumerate(index.read_text().splitlines(), start=1):
            try:
                item = json.loads(line)
                self._entries.append((folder / str(item["file"]), float(item["t_s"])))
            except (ValueError, KeyError, TypeError) as exc:
                raise SourceError(f"replay source: {index} line {n} is not a frame entry "
                                  f"({exc})") from None
        if not self._entries:
            raise SourceError(f"replay source: {index} lists no frames")
        self._config = config

    def _run(self) -> None:
        self._play_at_recorded_gaps(
            [t_s for _, t_s in self._entries],
            lambda i: self._publish_file(self._entries[i][0], self._config.max_width,
                                         self._config.max_height),
            self._config.loop)


class FrameRecorder:
    """Writes the frames the pipeline processed, and its state for each, to ``folder``.

    Writing happens on a :class:`~app.write_queue.WriteQueue` worker thread: when the disk
    is slower than the camera, frames beyond ``queue_size`` waiting are skipped
    (``skipped`` counts them), never the pipeline. A failed write is counted in ``failed``
    and its message kept in ``last_error``; the next frame is written as usual.

    folder: created if needed; must not hold a recording already.
    queue_size: frames waiting to be written at most.
    """

    def __init__(self, folder: Path, queue_size: int = 64) -> None:
        folder.mkdir(parents=True, exist_ok=True)
        if (folder / INDEX_FILE).exists():
            raise SourceError(f"{folder} already holds a recording; choose an empty folder")
        self.folder = folder
        self.written = 0
        self.skipped = 0
        self.failed = 0
        self.last_error = ""
        self._index = (folder / INDEX_FILE).open("a")
        self._states = (folder / STATE_FILE).open("a")
        self._queue = WriteQueue(self._write, self._failed, queue_size, name="frame-recorder")

    def add(self, frame: Frame, state: dict) -> None:
        """Queue ``frame`` and its state (``StateSnapshot.to_json()``) for writing."""
        if not self._queue.offer((frame, state)):
            self.skipped += 1

    def close(self) -> None:
        """Write what is queued, stop the writer and close the index files."""
        self._queue.close(timeout_s=10.0)
        self._index.close()
        self._states.close()

    def _write(self, item: tuple[Frame, dict]) -> None:
        frame, state = item
        name = f"{self.written:06d}.jpg"
        if not cv2.imwrite(str(self.folder / name), frame.image_bgr,
                           [cv2.IMWRITE_JPEG_QUALITY, 92]):
            raise SourceError(f"frame recorder: could not write {self.folder / name}")
        self._index.write(json.dumps({"file": name, "t_s": frame.timestamp_s,
                                      "index": frame.index, "source": frame.source}) + "\n")
        self._states.write(json.dumps(state) + "\n")
        self._index.flush()
        self._states.flush()
        self.written += 1

    def _failed(self, exc: Exception) -> None:
        self.failed += 1
        self.last_error = f"{type(exc).__name__}: {exc}"
