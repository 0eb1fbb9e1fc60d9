"""``GET /api/preview.jpg``: the newest frame the pipeline processed, small, with the hand
skeletons it found drawn on it: what the server sees, for the capture page's preview
(which shows it instead of the whole 3-D view, whose software drawing starves the page's
own camera stream).

``?width=PX`` picks the width (80…640 [px], default 320); 204 before the first frame.
The route (``app/ui/http/server.py``) answers what :func:`preview_reply` returns.
"""

from __future__ import annotations

import asyncio
from collections.abc import Sequence

import numpy as np

from app.perception.drawing import draw_hands
from app.seam.snapshot import StateSnapshot
from app.types import Hand
from app.ui.page.overlay_frames import encode_jpeg

PREVIEW_WIDTH_PX = (80, 640)
"""Smallest and largest preview width [px]."""


async def preview_reply(snap: StateSnapshot, raw_width: str) -> tuple[int, bytes | dict]:
    """(HTTP status, JPEG bytes or a JSON error body) for ``?width=raw_width``."""
    lo, hi = PREVIEW_WIDTH_PX
    if not raw_width.isdigit() or not lo <= int(raw_width) <= hi:
        return 400, {"error": f"width must be a whole number of pixels from {lo} to {hi} "
                              f"(got {raw_width[:20]!r})"}
    if snap.frame is None:
        return 204, b""
    width = min(int(raw_width), snap.frame.image_bgr.shape[1])
    # drawn and encoded off the event loop: an e-stop must not wait behind it
    data = await asyncio.get_running_loop().run_in_executor(
        None, _preview_jpeg, snap.frame.image_bgr, snap.hands, width)
    return 200, data


def _preview_jpeg(image_bgr: np.ndarray, hands: Sequence[Hand], width_px: int) -> bytes:
    return encode_jpeg(draw_hands(image_bgr, list(hands)), width_px)
