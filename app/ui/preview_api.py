"""``GET /api/preview.jpg``: the newest frame the pipeline processed, small, with the hand
skeletons it found drawn on it: what the server sees, for the capture page's preview
(which shows it instead of the whole 3-D view, whose software drawing starves the page's
own camera stream).

``?width=PX`` picks the width (80…640 [px], default 320); 204 before the first frame.
"""

from __future__ import annotations

import asyncio

import numpy as np

from app.perception.drawing import draw_hands
from app.ui.api import _Base
from app.ui.overlay_frames import encode_jpeg

PREVIEW_WIDTH_PX = (80, 640)
"""Smallest and largest preview width [px]."""


class PreviewHandler(_Base):
    async def get(self) -> None:
        raw = self.get_query_argument("width", "320")
        lo, hi = PREVIEW_WIDTH_PX
        if not raw.isdigit() or not lo <= int(raw) <= hi:
            self.reply(400, {"error": f"width must be a whole number of pixels from {lo} to "
                                      f"{hi} (got {raw[:20]!r})"})
            return
        snap = self.api.pipeline.snapshot()
        if snap.frame is None:
            self.set_status(204)
            self.finish()
            return
        width = min(int(raw), snap.frame.image_bgr.shape[1])
        # drawn and encoded off the event loop: an e-stop must not wait behind it
        data = await asyncio.get_running_loop().run_in_executor(
            None, _preview_jpeg, snap.frame.image_bgr, snap.hands, width)
        self.set_header("Content-Type", "image/jpeg")
        self.set_header("Cache-Control", "no-store")
        self.finish(data)


def _preview_jpeg(image_bgr: np.ndarray, hands, width_px: int) -> bytes:
    return encode_jpeg(draw_hands(image_bgr, hands), width_px)
