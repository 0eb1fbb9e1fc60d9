"""The one rule for accepting an image, wherever it comes from (perception, sources).

What is accepted: an ``(H, W, 3)`` ``uint8`` BGR ``numpy`` array with both sides in
``[MIN_SIDE_PX, MAX_SIDE_PX]``. Views that are not contiguous (slices, ``image[:, ::-1]``)
are accepted and copied. Large frames (4K and up to ``MAX_SIDE_PX``) are processed as they
are: the palm detector sees a 192×192 letterbox of the whole frame anyway.

What is refused, with an :class:`~app.errors.InvalidInputError` that says what was wrong
and how to fix it: ``None`` and non-arrays, empty arrays, grayscale ``(H, W)`` or
``(H, W, 1)``, BGRA and other channel counts, any dtype but ``uint8`` (float images with
NaN or infinite values are named as such), and frames smaller than ``MIN_SIDE_PX`` per side,
where the detector has too little to look at for an answer to mean anything. Nothing is
converted silently: a grayscale or BGRA image usually means a wrong capture setting that
the user wants to hear about. Sources pass their configured largest size as well.
"""

from __future__ import annotations

import numpy as np

from app.errors import InvalidInputError

MIN_SIDE_PX = 32
"""Smallest accepted image side in [px]."""

MAX_SIDE_PX = 16384
"""Largest accepted image side in [px] (OpenCV's warps are limited to 32767)."""

EXPECTED = "expected an (H, W, 3) uint8 BGR image"


def check_image(image_bgr: object, what: str = "image", max_width: int | None = None,
                max_height: int | None = None) -> np.ndarray:
    """Validate an image and return it as a C-contiguous array.

    image_bgr: the candidate, expected ``(H, W, 3)`` uint8 BGR.
    what: how the argument is called in error messages.
    max_width, max_height: a smaller largest size in [px] than ``MAX_SIDE_PX`` (a source's
        configured limit), or None.
    Returns the same pixels as an ``(H, W, 3)`` uint8 C-contiguous array (no copy when the
    input already is one).
    """
    if image_bgr is None:
        raise InvalidInputError(f"{what} is None; {EXPECTED}")
    if not isinstance(image_bgr, np.ndarray):
        raise InvalidInputError(
            f"{what} is a {type(image_bgr).__name__}, not a numpy array; {EXPECTED} "
            "(cv2.imread and camera reads give one)"
        )
    image = image_bgr
    if image.size == 0:
        raise InvalidInputError(f"{what} is empty (shape {image.shape}); {EXPECTED}")
    if image.ndim == 2 or (image.ndim == 3 and image.shape[2] == 1):
        raise InvalidInputError(
            f"{what} is grayscale (shape {image.shape}); {EXPECTED}; convert it with "
            "cv2.cvtColor(image, cv2.COLOR_GRAY2BGR)"
        )
    if image.ndim != 3:
        raise InvalidInputError(
            f"{what} has {image.ndim} dimensions (shape {image.shape}); {EXPECTED}"
            + ("; pass one frame at a time" if image.ndim == 4 else "")
        )
    channels = image.shape[2]
    if channels != 3:
        hint = "; drop alpha with cv2.cvtColor(image, cv2.COLOR_BGRA2BGR)" if channels == 4 else ""
        raise InvalidInputError(
            f"{what} has {channels} channels (shape {image.shape}); {EXPECTED}{hint}"
        )
    if image.dtype != np.uint8:
        if np.issubdtype(image.dtype, np.floating) and not np.isfinite(image).all():
            raise InvalidInputError(
                f"{what} contains NaN or infinite values (dtype {image.dtype}); {EXPECTED}"
            )
        raise InvalidInputError(
            f"{what} has dtype {image.dtype}; {EXPECTED} with values 0..255 "
            "(for floats in [0, 1]: (image * 255).round().astype(np.uint8))"
        )
    height, width = image.shape[:2]
    if min(height, width) < MIN_SIDE_PX:
        raise InvalidInputError(
            f"{what} is {width}x{height} px; each side must be at least {MIN_SIDE_PX} px"
        )
    if max(height, width) > MAX_SIDE_PX:
        raise InvalidInputError(
            f"{what} is {width}x{height} px; each side must be at most {MAX_SIDE_PX} px "
            "(resize it first, the detector works on a 192x192 view of the frame)"
        )
    if (max_width is not None and width > max_width) or (
            max_height is not None and height > max_height):
        raise InvalidInputError(
            f"{what} is {width}x{height} px, larger than {max_width}x{max_height} "
            "(the source's max_width x max_height; resize it or raise the limit)"
        )
    return np.ascontiguousarray(image)
