"""``replay:FILE.mcap``: the camera channel of an MCAP we wrote, played through the live
pipeline at its recorded timing (looping when asked)."""

from __future__ import annotations

import base64
import json
import time
from pathlib import Path

import cv2
import numpy as np
from mcap.reader import make_reader

from app.config import SourceConfig
from app.errors import InvalidInputError, SourceError
from app.images import check_image
from app.sources import ThreadedSource

CAMERA_TOPIC = "/camera/image"


class McapReplaySource(ThreadedSource):
    """Frames of ``path``'s ``/camera/image`` channel (foxglove.CompressedImage, JSON)."""

    def __init__(self, path: Path, config: SourceConfig) -> None:
        super().__init__(f"replay:{path}")
        if not path.is_file():
            raise SourceError(f"replay source: {path} not found (record one with "
                              "'handsfree serve --mcap FILE.mcap')")
        self._entries: list[tuple[float, bytes]] = []
        try:
            with path.open("rb") as fh:
                for _schema, channel, message in make_reader(fh).iter_messages(
                        topics=[CAMERA_TOPIC]):
                    if channel.message_encoding != "json":
                        raise SourceError(f"replay source: {path} {CAMERA_TOPIC} is "
                                          f"{channel.message_encoding}, not json")
                    data = base64.b64decode(json.loads(message.data)["data"])
                    self._entries.append((message.log_time / 1e9, data))
        except (ValueError, KeyError, TypeError, OSError) as exc:
            raise SourceError(f"replay source: {path} is not a readable MCAP recording "
                              f"({type(exc).__name__}: {exc})") from None
        if not self._entries:
            raise SourceError(f"replay source: {path} has no {CAMERA_TOPIC} messages")
        self._config = config

    @property
    def frame_count(self) -> int:
        return len(self._entries)

    def _run(self) -> None:
        while not self._stop.is_set():
            start = time.monotonic()
            t_first = self._entries[0][0]
            for t_s, jpeg in self._entries:
                self._stop.wait(max(0.0, start + (t_s - t_first) - time.monotonic()))
                if self._stop.is_set():
                    return
                image = cv2.imdecode(np.frombuffer(jpeg, np.uint8), cv2.IMREAD_COLOR)
                try:
                    image = check_image(image, "MCAP frame", self._config.max_width,
                                        self._config.max_height)
                except InvalidInputError as exc:
                    self._drop(f"MCAP frame at {t_s:.3f} s: {exc}")
                    continue
                self._publish(self._make_frame(image))
            if not self._config.loop:
                self._set_status("ended")
                return
