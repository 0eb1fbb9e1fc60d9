"""Decoding of images that arrive from outside (files, clients), checked by the one rule
of :func:`app.images.check_image`."""

from __future__ import annotations

import cv2
import numpy as np

from app.errors import InvalidInputError
from app.images import check_image


def decode_jpeg(data: bytes, max_width: int, max_height: int) -> np.ndarray:
    """Decode JPEG (or PNG) bytes to a checked (H, W, 3) uint8 BGR image.

    Raises :class:`InvalidInputError` for bytes that are not an image or of a wrong size.
    """
    if not data:
        raise InvalidInputError("empty frame (0 bytes)")
    buf = np.frombuffer(data, dtype=np.uint8)
    image = cv2.imdecode(buf, cv2.IMREAD_COLOR)
    if image is None:
        raise InvalidInputError(f"frame of {len(data)} bytes is not a decodable JPEG/PNG image")
    return check_image(image, "frame", max_width, max_height)
