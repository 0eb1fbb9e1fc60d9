"""The camera image as each viewer sees it, drawn and encoded once per overlay set.

Every viewer chooses its own overlays (``OverlayOptions``); viewers that chose the same
set share one drawing and one JPEG. A new frame clears the cache, so the cost of a frame
is bounded by the number of *distinct* overlay sets in use (at most 2⁶), not by the
number of viewers.
"""

from __future__ import annotations

import threading

import cv2
import numpy as np

from app.geometry.mapper import HandMapper
from app.seam.snapshot import StateSnapshot
from app.ui.page.camera_overlays import OverlayOptions, draw_overlays

JPEG_QUALITY = 75


def encode_jpeg(image_bgr: np.ndarray, width_px: int, quality: int = JPEG_QUALITY) -> bytes:
    """``image_bgr`` scaled to ``width_px`` [px] wide (aspect kept) as JPEG bytes."""
    h, w = image_bgr.shape[:2]
    if w != width_px:
        image_bgr = cv2.resize(image_bgr, (width_px, max(int(round(h * width_px / w)), 1)),
                               interpolation=cv2.INTER_AREA)
    ok, data = cv2.imencode(".jpg", image_bgr, [cv2.IMWRITE_JPEG_QUALITY, quality])
    if not ok:
        raise ValueError(f"could not encode a {image_bgr.shape} image as JPEG")
    return data.tobytes()


class OverlayFrames:
    """JPEGs of the newest frame with a given overlay set, cached for that frame.

    mapper: the live calibration (overlays map W back into the image).
    size_m: W's width and height [m].
    """

    def __init__(self, mapper: HandMapper, size_m: tuple[float, float]) -> None:
        self._mapper = mapper
        self._size_m = size_m
        self._lock = threading.Lock()
        self._frame_key: tuple[int, int] | None = None
        self._drawn: dict[OverlayOptions, np.ndarray] = {}
        self._jpegs: dict[tuple[OverlayOptions, int], bytes] = {}
        self.renders = 0
        """How many overlay drawings were made (a test counts them)."""

    def jpeg(self, snap: StateSnapshot, options: OverlayOptions, width_px: int) -> bytes | None:
        """The frame of ``snap`` with ``options`` drawn, ``width_px`` wide; None without a
        frame. Drawn once per (frame, options) and encoded once per width."""
        if snap.frame is None:
            return None
        key = (snap.seq, snap.frame.index)
        with self._lock:
            if key != self._frame_key:
                self._frame_key = key
                self._drawn.clear()
                self._jpegs.clear()
            data = self._jpegs.get((options, width_px))
            if data is not None:
                return data
            image = self._drawn.get(options)
            if image is None:
                image = draw_overlays(snap, self._mapper, self._size_m, options)
                if image is None:
                    return None
                self.renders += 1
                self._drawn[options] = image
            data = encode_jpeg(image, width_px)
            self._jpegs[(options, width_px)] = data
            return data
