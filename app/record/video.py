"""An MP4 (H.264, yuv420p) written frame by frame with PyAV, at a constant rate, and a
dataset's video key built on it (the MP4 and its running colour stats)."""

from __future__ import annotations

from fractions import Fraction
from pathlib import Path

import av
import numpy as np

from app.errors import InvalidInputError
from app.record import stats as S


class Mp4Writer:
    """Frame ``i`` is shown at ``i / fps`` [s]; a keyframe every ``fps`` frames so a reader
    can seek to any second.

    path: the file to write (its folder must exist).
    width, height: frame size [px]; H.264 needs even sizes, frames of another size are refused.
    crf: x264 quality (lower is better; 18 keeps PSNR well above 30 dB on camera images).
    """

    def __init__(self, path: Path, width: int, height: int, fps: int, crf: int = 18) -> None:
        if width % 2 or height % 2:
            raise InvalidInputError(f"video frames must have even sizes, not {width}x{height}")
        self.path = path
        self.frames = 0
        self._size = (height, width)
        self._container = av.open(str(path), mode="w")
        self._stream = self._container.add_stream("libx264", rate=fps)
        self._stream.width, self._stream.height = width, height
        self._stream.pix_fmt = "yuv420p"
        self._stream.time_base = Fraction(1, fps)
        self._stream.options = {"crf": str(crf), "preset": "veryfast", "g": str(fps),
                                "threads": "1"}

    def add(self, image_bgr: np.ndarray) -> None:
        """Append one (H, W, 3) uint8 BGR frame."""
        if image_bgr.shape[:2] != self._size:
            raise InvalidInputError(f"frame of {image_bgr.shape[1]}x{image_bgr.shape[0]} px in "
                                    f"a {self._size[1]}x{self._size[0]} recording")
        frame = av.VideoFrame.from_ndarray(np.ascontiguousarray(image_bgr), format="bgr24")
        frame.pts = self.frames
        for packet in self._stream.encode(frame):
            self._container.mux(packet)
        self.frames += 1

    def close(self) -> None:
        """Flush the encoder and close the file (closed even when the flush fails)."""
        try:
            for packet in self._stream.encode():
                self._container.mux(packet)
        finally:
            self._container.close()


class VideoTrack:
    """One video key of the episode in progress: its MP4 and its running colour stats."""

    def __init__(self, path: Path, width: int, height: int, fps: int) -> None:
        self.video = Mp4Writer(path, width, height, fps)
        self.rgb_sum = np.zeros(3)
        self.rgb_sumsq = np.zeros(3)
        self.rgb_lo = np.ones(3)
        self.rgb_hi = np.zeros(3)
        self.pixels = 0
        self._closed = False

    def add(self, image_bgr: np.ndarray) -> None:
        self.video.add(image_bgr)
        small = image_bgr[::8, ::8, ::-1].reshape(-1, 3).astype(np.float64) / 255.0
        self.rgb_sum += small.sum(axis=0)
        self.rgb_sumsq += (small**2).sum(axis=0)
        self.rgb_lo = np.minimum(self.rgb_lo, small.min(axis=0))
        self.rgb_hi = np.maximum(self.rgb_hi, small.max(axis=0))
        self.pixels += small.shape[0]

    def close(self) -> None:
        """Finish the MP4 (once: a failed save's discard may ask again)."""
        if not self._closed:
            self._closed = True
            self.video.close()

    def stats(self, frames: int) -> dict:
        return S.image_stats(self.rgb_sum, self.rgb_sumsq, self.rgb_lo, self.rgb_hi,
                             self.pixels, frames)
