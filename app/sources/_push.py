"""``browser``: frames pushed by clients (the capture page's websocket, ``POST /api/frame``).

The server threads call :meth:`PushSource.push_jpeg`; it decodes and checks the bytes and
publishes the frame into the newest-frame slot. Corrupt or wrongly sized frames are
dropped and counted, never passed on.
"""

from __future__ import annotations

import time

from app.config import SourceConfig
from app.errors import InvalidInputError
from app.security.image_header import ImageTooLargeError, check_size
from app.sources._base import FrameSource
from app.sources._images import decode_jpeg


class PushSource(FrameSource):
    """A source fed from outside; ``start`` only marks it as waiting for a client."""

    def __init__(self, config: SourceConfig, name: str = "browser") -> None:
        super().__init__(name)
        self._config = config

    def start(self) -> None:
        self._set_status("waiting")

    def check_size(self, data: bytes) -> None:
        """Refuse (and count) a frame whose header claims more pixels than allowed; raises
        :class:`ImageTooLargeError`. Costs only the parsing of the header."""
        try:
            check_size(data, self._config.max_width, self._config.max_height)
        except ImageTooLargeError as exc:
            self._drop(str(exc))
            raise
        except InvalidInputError:
            pass                                     # push_jpeg counts and reports it

    def push_jpeg(self, data: bytes, timestamp_s: float | None = None) -> bool:
        """Decode and publish one JPEG/PNG frame.

        data: the encoded image.
        timestamp_s: arrival time in [s] (``time.monotonic()``); now when None.
        Returns True when the frame was accepted, False when it was dropped (counted in
        :attr:`stats`, the reason in ``stats.last_error``).
        """
        arrival = time.monotonic() if timestamp_s is None else timestamp_s
        if self._stop.is_set():
            return False
        try:
            image = decode_jpeg(data, self._config.max_width, self._config.max_height)
        except InvalidInputError as exc:
            self._drop(str(exc))
            return False
        self._publish(self._make_frame(image, timestamp_s=arrival))
        return True
