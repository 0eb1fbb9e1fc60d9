"""``replay:FILE.mcap``: the camera channel of an MCAP we wrote, played through the live
pipeline at its recorded timing (looping when asked), or frame by frame as the pipeline
asks (``SourceConfig.every_frame``)."""

from __future__ import annotations

import base64
import json
from pathlib import Path

import cv2
import numpy as np
from mcap.reader import make_reader

from app.config import SourceConfig
from app.errors import SourceError
from app.sources import ThreadedSource
from app.worker import Clock

CAMERA_TOPIC = "/camera/image"


class McapReplaySource(ThreadedSource):
    """Frames of ``path``'s ``/camera/image`` channel (foxglove.CompressedImage, JSON).

    clock: paces the recorded gaps (the real clock by default).
    """

    def __init__(self, path: Path, config: SourceConfig, clock: Clock | None = None) -> None:
        super().__init__(f"replay:{path}", clock, config.every_frame)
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

    def _run(self) -> None:
        self._play_at_recorded_gaps([t_s for t_s, _ in self._entries], self._publish_entry,
                                    self._config.loop)

    def _publish_entry(self, i: int) -> None:
        t_s, jpeg = self._entries[i]
        self._publish_checked(cv2.imdecode(np.frombuffer(jpeg, np.uint8), cv2.IMREAD_COLOR),
                              "MCAP frame", f"MCAP frame at {t_s:.3f} s",
                              self._config.max_width, self._config.max_height)
