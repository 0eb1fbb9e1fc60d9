"""The page in real headless Chromium (Playwright, Debian's /usr/bin/chromium)."""

from __future__ import annotations

import re
from functools import partial
from pathlib import Path

import cv2
import numpy as np
import pytest
from apphelpers import PANEL_APP, hand_frames, http, make_app, write_y4m
from conftest import CHROMIUM_ARGS, new_context, new_page, settled_box, wait_until

pytestmark = [pytest.mark.browser, pytest.mark.slow]

# the page and its controls are under test here; Rethink's meshes (about 1 s of software
# WebGL a frame) are drawn and checked in test_robot_render.py
DEMO_APP_KWARGS = PANEL_APP


def _png(data: bytes) -> np.ndarray:
    return cv2.imdecode(np.frombuffer(data, np.uint8), cv2.IMREAD_COLOR)


_wait = partial(wait_until, timeout_s=20.0)


def test_demo_page_renders_the_moving_robot_and_controls_work(demo_app, browser) -> None:
    page = new_page(browser, viewport={"width": 1200, "height": 800})
    try:
        page.goto(demo_app.url)
        page.get_by_text("DEMO", exact=False).first.wait_for(timeout=30000)
        page.get_by_text("Gesture", exact=False).first.wait_for(timeout=30000)
        canvas = page.locator("canvas").first
        canvas.wait_for(timeout=30000)
        settled_box(canvas.bounding_box, timeout_s=60.0)  # the page's widgets streamed in
        wait_until(lambda: _png(canvas.screenshot()).std() > 10.0, 90.0,  # shaders compile
                   "the 3-D view drawn")
        # without control, Home is shown disabled (nobody moves the robot)
        home = page.get_by_role("button", name="Home")
        assert home.is_disabled()
        page.get_by_role("button", name="Take control").click()
        _wait(lambda: demo_app.arbiter.holder is not None, what="control taken")
        _wait(lambda: home.is_enabled(), what="Home enabled for the controller")
        page.get_by_role("checkbox", name="Enable (deadman)").check()
        _wait(lambda: demo_app.teleop.settings()["enabled"], what="enabled")
        first = _png(canvas.screenshot())
        assert first.std() > 10.0, "the 3-D view is blank"
        q0 = np.array(demo_app.pipeline.snapshot().robot.q)
        _wait(lambda: np.abs(np.array(demo_app.pipeline.snapshot().robot.q) - q0).max() > 0.05,
              what="robot moved")

        def drawn_moved() -> bool:
            second = _png(canvas.screenshot())
            return (np.abs(first.astype(int) - second.astype(int)).max(axis=2) > 30).mean() \
                > 0.002
        _wait(drawn_moved, what="the rendered robot moved")
        Path("/tmp/handsfree_demo_page.png").write_bytes(page.screenshot())

        # the controller switches the mode from the page
        page.get_by_role("combobox", name="Mode").click()
        page.get_by_role("option", name="continuous").click()
        _wait(lambda: demo_app.teleop.settings()["mode"] == "continuous", what="mode switched")
        # e-stop from the page latches the robot's e-stop
        page.get_by_role("button", name=re.compile(r"^E-STOP")).click()
        _wait(lambda: demo_app.controller.state.estop, what="e-stop latched")
        page.get_by_text("E-STOP latched", exact=False).first.wait_for(timeout=10000)
        page.get_by_role("button", name="Reset e-stop").click()
        _wait(lambda: not demo_app.controller.state.estop, what="e-stop reset")
    finally:
        page.close()
    # the controller went away: control released
    _wait(lambda: demo_app.arbiter.holder is None, what="control released on disconnect")
    # the capture page (at the API's root) links to this viser page
    page = new_page(browser)
    try:
        page.goto(demo_app.api_url + "/")
        link = page.locator("#viewer-link")
        _wait(lambda: link.get_attribute("href") == demo_app.url, what="viewer link")
        assert "Start camera" in page.content()
    finally:
        page.close()


def test_browser_camera_page_feeds_the_tracker(playwright, chromium_path, testdata,
                                               model_paths, tmp_path) -> None:
    from app.config import SourceConfig
    from app.sources import PushSource

    video = tmp_path / "hands.y4m"
    write_y4m(video, hand_frames(testdata)[:4], repeats=15)
    app = make_app(source=PushSource(SourceConfig()), scene_quality="light")
    try:
        browser = playwright.chromium.launch(executable_path=chromium_path, args=CHROMIUM_ARGS + [
            "--use-fake-device-for-media-stream", "--use-fake-ui-for-media-stream",
            f"--use-file-for-fake-video-capture={video}"])
        try:
            page = new_page(browser)
            page.goto(app.api_url + "/assets/capture.html?autostart=1&viewer=about:blank")
            _wait(lambda: page.evaluate("window.handsfreeCapture.accepted") >= 3,
                  timeout_s=60, what="frames accepted by the app")
            state = _wait(lambda: (s := http("GET", app.api_url + "/api/state")[1])["hands"]
                          and s, timeout_s=90, what="a hand detected")
            # the capture page tells its delivered frame rate and round-trip time
            _wait(lambda: page.evaluate("window.handsfreeCapture.fps") > 0, what="fps shown")
            assert page.evaluate("window.handsfreeCapture.rttMs") > 0
            assert "fps" in page.locator("#rate").inner_text()
            assert "round trip" in page.locator("#rate").inner_text()
        finally:
            browser.close()
        hand = state["hands"][0]
        assert len(hand["keypoints_px"]) == 21 and hand["presence"] > 0.5
        assert state["source"]["name"] == "browser" and not state["source"]["demo"]
        assert state["source"]["frames"] >= 3 and state["errors"] == []
    finally:
        app.stop()


def test_the_key_flow_on_a_second_loopback_address(browser) -> None:
    """Bound to 127.0.0.2 the page needs its key: without it only the "needs its key"
    page; the printed URL opens it and leaves a cookie, with which the page, its websocket
    and the capture page work."""
    app = make_app(host="127.0.0.2", **PANEL_APP)  # the key is under test, not the meshes
    context = new_context(browser, viewport={"width": 1200, "height": 800})
    try:
        page = context.new_page()
        page.goto(app.url + "/")
        page.get_by_text("needs its key", exact=False).first.wait_for(timeout=10000)
        page.goto(app.url + "/" + app.key_query)
        page.get_by_text("Gesture", exact=False).first.wait_for(timeout=30000)
        page.goto(app.url + "/")                         # the cookie is enough now
        page.get_by_text("Gesture", exact=False).first.wait_for(timeout=30000)
        page.get_by_role("button", name="Take control").click()
        _wait(lambda: app.arbiter.holder is not None, what="control taken over the websocket")
        capture = context.new_page()
        capture.goto(app.api_url + "/")
        assert "Start camera" in capture.content()
    finally:
        context.close()
        app.stop()
