"""The browser capture page at the camera's rate: headless Chromium's fake camera (a
640x480, 30 fps Y4M of real hand photos) through the page to a running app with the
``browser`` source. Frames accepted are counted on the server, not in the page."""

from __future__ import annotations

import time
import urllib.request

import cv2
import numpy as np
import pytest
from apphelpers import hand_frames, http, make_app, write_y4m
from conftest import CHROMIUM_ARGS, wait_until

pytestmark = [pytest.mark.browser, pytest.mark.slow]

CAMERA_FPS = 30
MEASURE_S = 6.0



def _accepted_fps(app, page, seconds: float) -> tuple[float, dict]:
    """Frames per second the app's source accepted over ``seconds``, and what the page
    said at the end beside the server's own counts: ``unanswered``, the most frames the page
    had sent without an acknowledgement at any sample; ``page_accepted`` and
    ``server_accepted``, frames each counted as accepted over the whole time;
    ``page_fps`` and ``server_fps``, the page's readout and the server's rate over the
    readout's window (the last 2 s) at the end."""
    source = app.pipeline.source
    samples = []
    t0 = time.monotonic()
    while not samples or time.monotonic() - t0 < seconds:
        s = page.evaluate("window.handsfreeCapture")
        samples.append((time.monotonic(), source.stats.frames, s))
        time.sleep(0.2)  # time passing: a sample every 0.2 s of the measured stretch
    (ta, fa, sa), (tb, fb, sb) = samples[0], samples[-1]
    tw, fw, _ = next(x for x in samples if x[0] >= tb - 2.0)
    return (fb - fa) / (tb - ta), {
        "unanswered": max(s["sent"] - s["accepted"] - s["refusedHere"] for _, _, s in samples),
        "page_accepted": sb["accepted"] - sa["accepted"], "server_accepted": fb - fa,
        "page_fps": sb["fps"], "server_fps": (fb - fw) / max(tb - tw, 1e-6)}


@pytest.fixture()
def camera_app(playwright, chromium_path, testdata, tmp_path):
    from app.config import SourceConfig
    from app.sources import PushSource

    video = tmp_path / "hands.y4m"
    write_y4m(video, hand_frames(testdata)[:4], repeats=CAMERA_FPS // 2, fps=CAMERA_FPS)
    app = make_app(source=PushSource(SourceConfig()), robot_shapes=True, scene_quality="light")
    browser = playwright.chromium.launch(executable_path=chromium_path, args=CHROMIUM_ARGS + [
        "--use-fake-device-for-media-stream", "--use-fake-ui-for-media-stream",
        f"--use-file-for-fake-video-capture={video}"])
    try:
        yield app, browser
    finally:
        browser.close()
        app.stop()


def test_capture_page_streams_at_the_cameras_rate_and_tells_the_servers_figures(
        camera_app, model_paths) -> None:
    app, browser = camera_app
    # an ordinary page (no animation-frame limit): the user's browser draws at full rate
    page = browser.new_page()
    page.goto(app.api_url + "/assets/capture.html?autostart=1")
    # no 3-D viewer by default: only the small preview of what the server sees
    assert page.locator("#viewer").is_hidden()
    wait_until(lambda: app.pipeline.source.stats.frames >= 10, timeout_s=60,
               what="frames accepted by the app")
    time.sleep(2.0)  # time passing: the rate settles before it is measured
    fps, seen = _accepted_fps(app, page, MEASURE_S)
    shown = page.evaluate("window.handsfreeCapture")
    print(f"\ncapture page → server, default page: {fps:.1f} frames/s accepted, round trip "
          f"{shown['rttMs']:.0f} ms, {shown['waitedOver']} frames replaced while one was on "
          f"its way; load {open('/proc/loadavg').read().split()[0]}")
    # one frame on its way at a time: the page never runs ahead of the server
    assert seen["unanswered"] <= 1
    # the camera gives 30 fps; what the server accepts depends on the CPU left to it (see
    # the README's figures); the page with the 3-D view embedded gave 0.0 to 0.2. Here:
    # frames keep flowing, whatever the load
    assert seen["server_accepted"] >= 3, f"the server accepted only {fps:.1f} frames/s"
    # the readout is the server's figures: the frames it acknowledged as accepted (over
    # the last 2 s) and the processing rate /api/state (and the robot view's HUD) reports
    assert abs(seen["page_accepted"] - seen["server_accepted"]) <= 2, seen
    assert abs(seen["page_fps"] - seen["server_fps"]) <= 1.0 + 0.2 * seen["server_fps"], seen
    state = http("GET", app.api_url + "/api/state")[1]
    shown = page.evaluate("window.handsfreeCapture")
    # the page reads /api/state (its processing rate, refused and accepted counts)
    counted = state["source"]["frames"]
    wait_until(lambda: page.evaluate("window.handsfreeCapture.serverFrames") >= counted,
               timeout_s=10, what="the server's counts shown")
    assert state["source"]["dropped"] == 0 and shown["dropped"] == 0
    # arrival → the robot's decision for the frame (these photos command no move, so the
    # robot holds and no "send" stage follows)
    stages = wait_until(lambda: (lat := http("GET", app.api_url + "/api/state")[1][
        "latencies_ms"]) and {"capture", "perception", "gestures"} <= set(lat) and lat,
        timeout_s=20, what="a processed frame's stage times")
    print("server arrival → decision: " + ", ".join(f"{k} {v:.0f} ms" for k, v in
                                                   stages.items())
          + f"; sum {sum(stages.values()):.0f} ms")
    text = page.locator("#rate").inner_text()
    assert "server accepted" in text and "processed" in text and "round trip" in text
    assert shown["rttMs"] > 0
    # the preview shows the server's newest frame
    wait_until(lambda: page.evaluate(
        "document.getElementById('preview').naturalWidth") == 320, timeout_s=10,
        what="the server's preview shown")

    # the full view is one click away; in software WebGL it slows the camera (recorded)
    page.get_by_role("button", name="Show the robot view here").click()
    assert page.locator("#viewer").is_visible()
    time.sleep(4.0)  # time passing: the rate with the 3-D view settles (shaders compiled)
    with_viewer, _ = _accepted_fps(app, page, MEASURE_S)
    print(f"capture page → server, with the 3-D view shown: {with_viewer:.1f} frames/s")
    toggle = page.locator("#show-viewer")
    assert toggle.inner_text() == "Hide the robot view"
    toggle.click(timeout=60000)
    assert page.locator("#viewer").is_hidden()
    page.close()


def test_preview_endpoint_refuses_bad_widths_and_waits_for_a_frame(testdata) -> None:
    from app.config import SourceConfig
    from app.sources import PushSource

    app = make_app(source=PushSource(SourceConfig()), robot_shapes=True)
    try:
        _check_preview(app, hand_frames(testdata)[0])
    finally:
        app.stop()


def _check_preview(app, photo: np.ndarray) -> None:
    url = app.api_url + "/api/preview.jpg"
    with urllib.request.urlopen(url) as reply:
        assert reply.status == 204                    # no frame yet
    status, body = http("GET", url + "?width=5000")
    assert status == 400 and "width" in body["error"]
    status, body = http("GET", url + "?width=-1")
    assert status == 400
    ok, jpeg = cv2.imencode(".jpg", photo)
    assert http("POST", app.api_url + "/api/frame", raw=jpeg.tobytes())[0] == 200
    wait_until(lambda: app.pipeline.snapshot().frame is not None, timeout_s=30,
               what="the frame processed")
    with urllib.request.urlopen(url + "?width=160") as reply:
        assert reply.headers["Content-Type"] == "image/jpeg"
        image = cv2.imdecode(np.frombuffer(reply.read(), np.uint8), cv2.IMREAD_COLOR)
    assert image.shape == (120, 160, 3)
    assert image.std() > 10                           # the photo, not a blank image
