"""An MP4 (H.264, yuv420p) written frame by frame with PyAV, at a constant rate."""

from __future__ import annotations

from fractions import Fraction
from pathlib import Path

import av
import numpy as np

from app.errors import InvalidInputError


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
