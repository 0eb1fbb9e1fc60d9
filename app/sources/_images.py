"""Decoding of images that arrive from outside (files, clients), checked by the one rule
of :func:`app.images.check_image`; the claimed size is read from the header first
(:mod:`app.security.image_header`)."""

from __future__ import annotations

import cv2
import numpy as np

from app.errors import InvalidInputError
from app.images import check_image
from app.security.image_header import ImageTooLargeError, check_size


def decode_jpeg(data: bytes, max_width: int, max_height: int) -> np.ndarray:
    """Decode JPEG (or PNG) bytes to a checked (H, W, 3) uint8 BGR image.

    Raises :class:`InvalidInputError` for bytes that are not an image or of a wrong size;
    a size over the limit is read from the header and refused before any decode
    (:class:`app.security.image_header.ImageTooLargeError`).
    """
    if not data:
        raise InvalidInputError("empty frame (0 bytes)")
    try:
        check_size(data, max_width, max_height)  # before the decoder allocates anything
    except ImageTooLargeError:
        raise
    except InvalidInputError as exc:
        raise InvalidInputError(f"frame of {len(data)} bytes is not a decodable JPEG/PNG "
                                f"image: {exc}") from None
    buf = np.frombuffer(data, dtype=np.uint8)
    image = cv2.imdecode(buf, cv2.IMREAD_COLOR)
    if image is None:
        raise InvalidInputError(f"frame of {len(data)} bytes is not a decodable JPEG/PNG image")
    return check_image(image, "frame", max_width, max_height)
