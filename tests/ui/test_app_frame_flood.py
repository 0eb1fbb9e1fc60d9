"""Pushed frames cannot stall the API: a bomb is refused from its header, decoding runs off
the API's event loop, and an e-stop is answered fast while clients flood frames."""

from __future__ import annotations

import http.client
import os
import sys
import threading
import time
from pathlib import Path
from urllib.parse import urlparse

import cv2
import numpy as np
import pytest
from apphelpers import http as request
from apphelpers import make_app, wait_until

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "security"))
from test_image_header import bomb_jpeg  # noqa: E402


def _pusher(api_url: str, body: bytes, stop: threading.Event, codes: list[int]) -> None:
    """Push ``body`` to /api/frame as fast as the server answers, on one connection."""
    url = urlparse(api_url)
    conn = http.client.HTTPConnection(url.hostname, url.port, timeout=30)
    while not stop.is_set():
        conn.request("POST", "/api/frame", body, {"Content-Type": "image/jpeg"})
        response = conn.getresponse()
        response.read()
        codes.append(response.status)
    conn.close()


@pytest.mark.slow
def test_bombs_get_413_fast_and_estop_is_answered_under_a_frame_flood() -> None:
    from app.config import SourceConfig
    from app.sources import PushSource

    app = make_app(source=PushSource(SourceConfig()))
    stop = threading.Event()
    codes: list[int] = []
    try:
        api = app.api_url
        bomb = bomb_jpeg()
        bomb_ms = []
        for _ in range(3):                       # the best of 3: a busy machine's scheduler
            t0 = time.perf_counter()             # is not what is measured; a decode is (s)
            status, body = request("POST", api + "/api/frame", raw=bomb)
            bomb_ms.append((time.perf_counter() - t0) * 1e3)
            assert status == 413 and "20000x20000" in body["error"]
        assert min(bomb_ms) < 50, bomb_ms
        big = np.random.default_rng(1).integers(0, 255, (1080, 1920, 3), np.uint8)
        frame = cv2.imencode(".jpg", big, [cv2.IMWRITE_JPEG_QUALITY, 95])[1].tobytes()
        pushers = [threading.Thread(target=_pusher, args=(api, b, stop, codes), daemon=True)
                   for b in (bomb, bomb, frame, frame)]
        for p in pushers:
            p.start()
        wait_until(lambda: {200, 413} <= set(codes) and len(codes) >= 8, 20.0,
                   "the flood under way (bombs refused, frames taken)")
        times_ms = []
        for _ in range(10):
            t0 = time.perf_counter()
            status, _ = request("POST", api + "/api/command", {"estop": True})
            times_ms.append((time.perf_counter() - t0) * 1e3)
            assert status == 200
            time.sleep(0.1)  # time passing: the presses spread over the flood
        stop.set()
        for p in pushers:
            p.join(timeout=30)
        print(f"e-stop under flood: median {np.median(times_ms):.1f} ms, max "
              f"{max(times_ms):.1f} ms; {len(codes)} frames pushed; load average "
              f"{os.getloadavg()[0]:.2f}")
        assert 413 in codes and 200 in codes and set(codes) <= {200, 413}
        # the median: one answer delayed by another engineer's job on a busy 2-core
        # machine is no stall; answers waiting behind decodes (seconds each) would be
        assert np.median(times_ms) < 100, times_ms
    finally:
        stop.set()
        app.stop()
