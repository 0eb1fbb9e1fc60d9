"""Checks and decoding for images that arrive from outside (files, clients)."""

from __future__ import annotations

import cv2
import numpy as np

from app.errors import InvalidInputError
from app.security.image_header import ImageTooLargeError, check_size

MIN_SIDE_PX = 32
"""Smallest accepted image side in [px]; the palm detector needs at least this much."""


def check_image(image: object, max_width: int, max_height: int) -> np.ndarray:
    """Return ``image`` as a (H, W, 3) uint8 BGR array, or raise :class:`InvalidInputError`.

    image: candidate array; (H, W, 3) uint8 expected; (H, W) grayscale is converted.
    max_width, max_height: largest accepted size in [px].
    """
    if not isinstance(image, np.ndarray) or image.size == 0:
        raise InvalidInputError("empty image or not an array")
    if image.dtype != np.uint8:
        raise InvalidInputError(f"image dtype must be uint8, got {image.dtype}")
    if image.ndim == 2:
        image = cv2.cvtColor(image, cv2.COLOR_GRAY2BGR)
    if image.ndim != 3 or image.shape[2] not in (3, 4):
        raise InvalidInputError(f"image must be (H, W, 3) BGR, got shape {image.shape}")
    if image.shape[2] == 4:
        image = cv2.cvtColor(image, cv2.COLOR_BGRA2BGR)
    h, w = image.shape[:2]
    if h < MIN_SIDE_PX or w < MIN_SIDE_PX:
        raise InvalidInputError(f"image {w}x{h} px is smaller than {MIN_SIDE_PX}x{MIN_SIDE_PX}")
    if w > max_width or h > max_height:
        raise InvalidInputError(f"image {w}x{h} px is larger than {max_width}x{max_height}")
    return np.ascontiguousarray(image)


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
    return check_image(image, max_width, max_height)
