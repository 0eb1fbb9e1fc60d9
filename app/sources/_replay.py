"""``replay:DIR``: a session written by :class:`FrameRecorder`, played at its own timing.

A recording is a folder of JPEG frames plus ``frames.jsonl``, one line per frame:
``{"file": "000042.jpg", "t_s": 12.345, "index": 42, "source": "camera:0"}`` (``t_s`` the
capture time in [s] on the recording machine's monotonic clock). The recorder also writes
``state.jsonl``, what the app made of each frame (``StateSnapshot.to_json``), so a replay
can be compared with the original run.
"""

from __future__ import annotations

import json
import queue
import threading
import time
from pathlib import Path

import cv2

from app.config import SourceConfig
from app.errors import SourceError
from app.sources._base import ThreadedSource
from app.types import Frame

INDEX_FILE = "frames.jsonl"
STATE_FILE = "state.jsonl"


class ReplaySource(ThreadedSource):
    """Plays a recording with the recorded gaps between frames (looping when asked).

    folder: a folder written by :class:`FrameRecorder`.
    """

    def __init__(self, folder: Path, config: SourceConfig) -> None:
        super().__init__(f"replay:{folder}")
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
        while not self._stop.is_set():
            start = time.monotonic()
            t_first = self._entries[0][1]
            for path, t_s in self._entries:
                self._stop.wait(max(0.0, start + (t_s - t_first) - time.monotonic()))
                if self._stop.is_set():
                    return
                self._publish_file(path, self._config.max_width, self._config.max_height)
            if not self._config.loop:
                self._set_status("ended")
                return


class FrameRecorder:
    """Writes the frames the pipeline processed, and its state for each, to ``folder``.

    Writing happens in its own thread behind a bounded queue: when the disk is slower than
    the camera, frames are skipped (``skipped`` counts them), never the pipeline.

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
        self._queue: queue.Queue = queue.Queue(maxsize=queue_size)
        self._thread = threading.Thread(target=self._run, name="recorder", daemon=True)
        self._thread.start()

    def add(self, frame: Frame, state: dict) -> None:
        """Queue ``frame`` and its state (``StateSnapshot.to_json()``) for writing."""
        try:
            self._queue.put_nowait((frame, state))
        except queue.Full:
            self.skipped += 1

    def close(self) -> None:
        """Write what is queued and stop."""
        self._queue.put(None)
        self._thread.join(timeout=10.0)

    def _run(self) -> None:
        with (self.folder / INDEX_FILE).open("a") as index, \
                (self.folder / STATE_FILE).open("a") as states:
            while (item := self._queue.get()) is not None:
                frame, state = item
                name = f"{self.written:06d}.jpg"
                cv2.imwrite(str(self.folder / name), frame.image_bgr,
                            [cv2.IMWRITE_JPEG_QUALITY, 92])
                index.write(json.dumps({"file": name, "t_s": frame.timestamp_s,
                                        "index": frame.index, "source": frame.source}) + "\n")
                states.write(json.dumps(state) + "\n")
                self.written += 1
