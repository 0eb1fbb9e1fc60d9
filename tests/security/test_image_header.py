"""Image sizes read from JPEG/PNG headers, checked against OpenCV's own encoder and
decoder; a decompression bomb is refused before any decode."""

from __future__ import annotations

import time

import cv2
import numpy as np
import pytest

from app.errors import InvalidInputError
from app.security.image_header import ImageTooLargeError, check_size, read_header
from app.sources import decode_jpeg


def bomb_jpeg(width_px: int = 20000, height_px: int = 20000) -> bytes:
    """A tiny real JPEG whose frame header (SOF0) is rewritten to claim another size."""
    data = bytearray(cv2.imencode(".jpg", np.zeros((16, 16, 3), np.uint8))[1].tobytes())
    sof = data.index(b"\xff\xc0")
    data[sof + 5:sof + 9] = height_px.to_bytes(2, "big") + width_px.to_bytes(2, "big")
    return bytes(data)


@pytest.mark.parametrize("ext,params", [
    (".jpg", []), (".jpg", [cv2.IMWRITE_JPEG_PROGRESSIVE, 1]), (".png", [])])
@pytest.mark.parametrize("shape", [(48, 64), (1080, 1920), (37, 501)])
def test_header_size_is_what_opencv_decodes(ext, params, shape) -> None:
    image = np.random.default_rng(0).integers(0, 255, (*shape, 3), np.uint8)
    data = cv2.imencode(ext, image, params)[1].tobytes()
    header = read_header(data)
    decoded = cv2.imdecode(np.frombuffer(data, np.uint8), cv2.IMREAD_COLOR)
    assert (header.height_px, header.width_px) == decoded.shape[:2] == shape
    assert header.kind == ("png" if ext == ".png" else "jpeg")


def test_a_decompression_bomb_is_refused_from_its_header_in_milliseconds() -> None:
    bomb = bomb_jpeg()
    assert len(bomb) < 1000
    t0 = time.perf_counter()
    with pytest.raises(ImageTooLargeError, match="20000x20000"):
        decode_jpeg(bomb, 3840, 2160)
    # decoding the 20000x20000 image it announces takes seconds and 1.2 GB; reading its
    # header takes microseconds, well inside this even on a busy machine
    assert time.perf_counter() - t0 < 0.5
    with pytest.raises(ImageTooLargeError):
        check_size(bomb_jpeg(4000, 100), 3840, 2160)


@pytest.mark.parametrize("data", [b"", b"GIF89a....", b"\xff\xd8", b"\xff\xd8\xff\xe0\x00",
                                  b"\xff\xd8\x00\x00\x00\x00", b"\x89PNG\r\n\x1a\n\x00",
                                  b"\xff\xd8\xff\xda\x00\x08abcdef"])
def test_malformed_headers_are_refused_with_a_reason(data) -> None:
    with pytest.raises(InvalidInputError):
        read_header(data)


def test_pushed_frames_are_limited_to_4k_by_default() -> None:
    from app.config import SourceConfig
    from app.sources import PushSource

    source = PushSource(SourceConfig())
    source.start()
    with pytest.raises(ImageTooLargeError, match="3840x2160"):
        source.check_size(bomb_jpeg(3841, 2160))
    source.check_size(bomb_jpeg(3840, 2160))          # at the limit: passed on to decode
    assert source.stats.dropped == 1
