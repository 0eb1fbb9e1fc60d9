"""Cameras, stream URLs and video files through OpenCV's ``VideoCapture``.

A camera that disappears (read fails) is closed and reopened with exponential back-off;
meanwhile no frame arrives, so the pipeline reports the source as stalled and the robot
holds. A video file paces itself at its own frame rate (or goes frame by frame as the
pipeline asks, ``SourceConfig.every_frame``) and loops when asked.

A video whose file says how to turn it for display (a phone's, filmed upright) is shown
turned so, by us: OpenCV's own auto-rotation is switched off and its reading of the
file's rotation (``CAP_PROP_ORIENTATION_META``) applied with ``cv2.rotate``, so the frames
do not depend on whether this OpenCV build or backend rotates by default.
"""

from __future__ import annotations

import cv2

from app.config import SourceConfig
from app.errors import SourceError
from app.sources._base import ThreadedSource

_UPRIGHT = {90: cv2.ROTATE_90_CLOCKWISE, 180: cv2.ROTATE_180,
            270: cv2.ROTATE_90_COUNTERCLOCKWISE}
"""The turn that shows a frame upright, by the file's rotation (OpenCV's
``CAP_PROP_ORIENTATION_META``, degrees counter-clockwise)."""


def upright_turn(cap: cv2.VideoCapture) -> int | None:
    """The ``cv2.rotate`` code that shows ``cap``'s frames upright (None: as decoded), with
    OpenCV's auto-rotation switched off on ``cap``."""
    cap.set(cv2.CAP_PROP_ORIENTATION_AUTO, 0)
    degrees = int(round(cap.get(cv2.CAP_PROP_ORIENTATION_META) or 0)) % 360
    return _UPRIGHT.get(degrees)


class OpenCVSource(ThreadedSource):
    """``camera:N``, ``url:URL`` or ``file:VIDEO``.

    target: camera index (int) or a URL / file path (str).
    kind: ``camera``, ``url`` or ``file``.
    config: sizes, pacing and back-off.
    """

    def __init__(self, target: int | str, kind: str, config: SourceConfig) -> None:
        super().__init__(f"{kind}:{target}", every_frame=config.every_frame and kind == "file")
        self._target = target
        self._kind = kind
        self._config = config
        self._cap: cv2.VideoCapture | None = None
        self._turn: int | None = None

    def open_once(self) -> None:
        """Open the device now; raise :class:`SourceError` when it does not deliver a frame."""
        cap = self._open()
        if cap is None:
            raise SourceError(f"could not open {self.name}")
        self._cap = cap

    def _open(self) -> cv2.VideoCapture | None:
        cap = cv2.VideoCapture(self._target)
        if not cap.isOpened():
            cap.release()
            return None
        if self._kind == "camera":
            cap.set(cv2.CAP_PROP_FRAME_WIDTH, self._config.width)
            cap.set(cv2.CAP_PROP_FRAME_HEIGHT, self._config.height)
            cap.set(cv2.CAP_PROP_BUFFERSIZE, 1)
        self._turn = upright_turn(cap)
        return cap

    def _frame_period_s(self, cap: cv2.VideoCapture) -> float:
        if self._kind != "file":
            return 0.0
        fps = cap.get(cv2.CAP_PROP_FPS)
        return 1.0 / (fps if fps and fps > 0 else self._config.fps)

    def _run(self) -> None:
        backoff = self._config.reopen_min_s
        cap = self._cap
        while not self._stop.is_set():
            if cap is None:
                if self._kind != "file":
                    self._count_reopen()
                cap = self._open()
                if cap is None:
                    self._set_status("reopening", f"{self.name} unavailable; retrying in "
                                                  f"{backoff:.2f} s")
                    self._stop.wait(backoff)
                    backoff = min(2.0 * backoff, self._config.reopen_max_s)
                    continue
            period = self._frame_period_s(cap)
            next_t = self._clock.now()
            while not self._stop.is_set():
                ok, image = cap.read()
                if not ok or image is None:
                    break
                if not self._next_turn(next_t - self._clock.now()):
                    break
                if self._turn is not None:
                    image = cv2.rotate(image, self._turn)
                self._publish(self._make_frame(image, self._clock.now()))
                backoff = self._config.reopen_min_s
                next_t += period
            cap.release()
            cap = None
            if self._stop.is_set():
                break
            if self._kind == "file" and not self._config.loop:
                self._set_status("ended")
                return
            if self._kind != "file":
                self._set_status("reopening", f"{self.name} stopped delivering frames")
        if cap is not None:
            cap.release()
