"""The size of a JPEG or PNG image read from its header, before any decode.

A decoder allocates width × height × channels bytes for whatever the header claims: a
691-byte JPEG that claims 20000×20000 px costs over a gigabyte and many seconds to refuse.
Reading the claimed size first lets a server refuse such a frame at the cost of a few
hundred bytes of parsing.
"""

from __future__ import annotations

import struct
from dataclasses import dataclass

from app.errors import InvalidInputError

_PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"
_JPEG_SOF = frozenset(range(0xC0, 0xD0)) - {0xC4, 0xC8, 0xCC}
"""Start-of-frame markers (baseline, progressive, lossless, …); C4 DHT, C8 JPG and CC DAC
share the range but are no frame headers."""
_JPEG_STANDALONE = frozenset(range(0xD0, 0xDA)) | {0x01}
"""Markers without a length field (RSTn, SOI, EOI, TEM)."""


class ImageTooLargeError(InvalidInputError):
    """The header claims more pixels than allowed (HTTP 413)."""


@dataclass(frozen=True)
class ImageHeader:
    """What an image's header claims: ``kind`` ``jpeg`` or ``png``, size in [px]."""

    kind: str
    width_px: int
    height_px: int


def read_header(data: bytes) -> ImageHeader:
    """The format and size an encoded image claims; raises InvalidInputError when ``data``
    is no JPEG or PNG or its header is cut short."""
    view = memoryview(data)
    if bytes(view[:8]) == _PNG_SIGNATURE:
        return _png(view)
    if bytes(view[:2]) == b"\xff\xd8":
        return _jpeg(view)
    raise InvalidInputError(f"frame of {len(data)} bytes is neither a JPEG nor a PNG image "
                            "(wrong signature)")


def check_size(data: bytes, max_width_px: int, max_height_px: int) -> ImageHeader:
    """:func:`read_header`, raising :class:`ImageTooLargeError` when the claimed size is
    over ``max_width_px`` × ``max_height_px``."""
    header = read_header(data)
    if header.width_px > max_width_px or header.height_px > max_height_px:
        raise ImageTooLargeError(
            f"frame header claims {header.width_px}x{header.height_px} px, more than the "
            f"{max_width_px}x{max_height_px} px allowed; send smaller frames")
    return header


def _png(view: memoryview) -> ImageHeader:
    # signature (8), chunk length (4), b"IHDR" (4), width (4), height (4)
    if len(view) < 24 or bytes(view[12:16]) != b"IHDR":
        raise InvalidInputError("PNG frame without its IHDR header")
    width, height = struct.unpack(">II", view[16:24])
    return ImageHeader("png", width, height)


def _jpeg(view: memoryview) -> ImageHeader:
    pos = 2
    n = len(view)
    while pos + 4 <= n:
        if view[pos] != 0xFF:
            raise InvalidInputError(f"JPEG frame has no marker at byte {pos}; corrupt header")
        marker = view[pos + 1]
        if marker == 0xFF:                           # fill byte before a marker
            pos += 1
            continue
        if marker in _JPEG_STANDALONE:
            pos += 2
            continue
        if marker == 0xD9 or marker == 0xDA:         # EOI or scan data before any frame
            break
        length = struct.unpack(">H", view[pos + 2:pos + 4])[0]
        if length < 2:
            raise InvalidInputError(f"JPEG segment at byte {pos} has length {length}; corrupt")
        if marker in _JPEG_SOF:
            if pos + 9 > n:
                break
            height, width = struct.unpack(">HH", view[pos + 5:pos + 9])
            return ImageHeader("jpeg", width, height)
        pos += 2 + length
    raise InvalidInputError("JPEG frame without a frame header (SOF) before its image data")
