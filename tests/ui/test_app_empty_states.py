"""What the camera panel says when there is no live image: it follows the source, says
what to do, and never shows the previous source's frame."""

from __future__ import annotations

from functools import partial

import cv2
import numpy as np
from apphelpers import make_app, wait_until

_wait = partial(wait_until, timeout_s=15.0)


def test_switching_source_clears_the_panel_and_says_what_to_do() -> None:
    app = make_app(robot_shapes=True)
    try:
        camera = app.page.camera
        _wait(lambda: camera.empty is None and "DEMO" in camera.state.banner,
              what="the demo live")
        app.switch_source("browser")
        empty = _wait(lambda: camera.empty, what="the panel cleared")
        assert "Waiting for your camera" in empty.markdown
        assert f"]({app.api_url}/)" in empty.markdown, "no link to the capture page"
        _wait(lambda: camera.state.empty == empty.markdown, what="every viewer's empty state")
        assert "DEMO" not in camera.state.banner
        assert "browser" in camera.state.banner
        # the placeholder replaced the last demo frame (a dark image, not the table)
        shown = cv2.imdecode(np.frombuffer(camera.placeholder_jpeg(640), np.uint8),
                             cv2.IMREAD_COLOR)
        assert shown.shape[1] == 640 and shown.mean() < 60
        # served on loopback only: no QR code (a phone could not reach it)
        assert camera.state.qr == ""
        app.switch_source("camera:7")
        empty = _wait(lambda: camera.empty is not None and "camera:7" in camera.empty.markdown
                      and "not delivering" in camera.empty.markdown, what="missing camera said")
        app.switch_source("demo")
        _wait(lambda: camera.empty is None and "DEMO" in camera.state.banner,
              what="the demo back")
    finally:
        app.stop()


def test_an_exposed_server_offers_a_qr_code_of_the_capture_page() -> None:
    """(Tests bind loopback only: the page is told it is exposed, as ``--host`` would.)"""
    import pytest

    from app.ui.page.operator_page import lan_address

    if lan_address() is None:
        pytest.skip("this machine has no local-network address")
    app = make_app(robot_shapes=True)
    try:
        app.page.set_api(app.api_url, app.api.port)
        app.switch_source("browser")
        camera = app.page.camera
        _wait(lambda: camera.state.qr, what="QR code shown")
        assert app.page.qr_url == f"http://{lan_address()}:{app.api.port}/"
        assert "<svg" in camera.state.qr
    finally:
        app.stop()
