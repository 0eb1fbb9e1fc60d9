"""The camera view in real headless Chromium: on a phone it is in view under the E-STOP
without scrolling and the 3-D view still shows; on a desktop it is the large docked panel;
each page is sent only the image it shows (and follows when resized across the phone
breakpoint); each viewer's overlay switches change that viewer's image only, by pixels."""

from __future__ import annotations

import base64
import time
from functools import partial

import cv2
import numpy as np
import pytest
from apphelpers import ESTOP, PANEL_APP, wait_until
from conftest import new_page, settled_box

from app.ui.page.viewer_layout import Layout

pytestmark = pytest.mark.browser

PHONE_IMAGE = "[data-testid=hf-phone-camera] img"

_wait = partial(wait_until, timeout_s=20.0)


DEMO_APP_KWARGS = PANEL_APP


def _open(browser, app, width: int, height: int):
    """A new page of ``app`` at ``width`` x ``height``, once its safety bar is drawn."""
    page = new_page(browser, viewport={"width": width, "height": height})
    page.goto(app.url)
    for ready in (page.get_by_role("button", name=ESTOP), page.get_by_test_id("hf-chip")):
        ready.wait_for(timeout=60000)
    return page


_FINGERPRINT = "e => e ? e.src.length + ':' + e.src.slice(-48) : ''"
"""A short fingerprint of an ``<img>``'s ``src`` ("" for no image)."""


def _phone_source(page) -> str:
    return page.evaluate(f"s => ({_FINGERPRINT})(document.querySelector(s))", PHONE_IMAGE)


def _sources(read, seconds: float = 2.5, enough: int | None = None) -> list[str]:
    """What an image shows (``read()``: its fingerprint), sampled every 0.1 s for
    ``seconds`` [s], or until it has changed ``enough`` times."""
    seen: list[str] = []
    for _ in range(int(seconds / 0.1)):
        seen.append(read())
        if enough is not None and _changes(seen) >= enough:
            break
        time.sleep(0.1)  # time passing: how often the picture changes over ``seconds``
    return seen


def _changes(seen: list[str]) -> int:
    return sum(a != b for a, b in zip(seen, seen[1:]))


def _inside(box, width: int, height: int) -> bool:
    return (box is not None and box["x"] >= 0 and box["y"] >= 0
            and box["x"] + box["width"] <= width and box["y"] + box["height"] <= height)


def _box(page, selector: str):
    """The bounding box of the element ``selector`` now, measured in one go (the phone
    image is replaced with every frame), or None."""
    return page.evaluate("""s => { const e = document.querySelector(s); if (!e) return null;
        const r = e.getBoundingClientRect();
        return r.width > 0 ? {x: r.x, y: r.y, width: r.width, height: r.height} : null; }""",
                         selector)


def _docked_image(page):
    """The camera image of the docked panel (the only image labelled "camera" there)."""
    return page.get_by_text("camera", exact=True).locator(
        "xpath=following-sibling::div[1]//img").first


def test_on_a_phone_the_camera_and_estop_are_in_view_and_the_robot_shows(demo_app,
                                                                          browser) -> None:
    width, height = 390, 844
    before = set(demo_app.server.get_clients())
    page = _open(browser, demo_app, width, height)
    try:
        (client_id,) = set(demo_app.server.get_clients()) - before
        image = page.locator(PHONE_IMAGE)
        image.wait_for(timeout=20000)
        _wait(lambda: image.evaluate("e => e.complete && e.naturalWidth") == 320,
              what="the phone image loaded")
        assert page.evaluate("window.scrollY") == 0
        estop = settled_box(page.get_by_role("button", name=ESTOP).bounding_box)
        camera = settled_box(lambda: _box(page, PHONE_IMAGE))
        assert _inside(estop, width, height), f"E-STOP not in view: {estop}"
        assert _inside(camera, width, height), f"camera not in view without scrolling: {camera}"
        assert camera["y"] > estop["y"], "the camera sits under the safety bar"
        # as wide as the image sent (320 px), not a thumbnail
        assert camera["width"] >= 0.6 * width and camera["height"] >= 180, f"small: {camera}"
        # the image shows the camera (the demo's table), not a placeholder
        shot = cv2.imdecode(np.frombuffer(page.screenshot(clip=camera), np.uint8),
                            cv2.IMREAD_COLOR)
        assert shot.std() > 20, "the phone image is blank"
        # the 3-D view is not hidden: some points of the canvas are the canvas itself
        canvas = page.locator("canvas").first.bounding_box()
        visible = page.evaluate(
            """([x0, y0, w, h]) => { let n = 0;
                 for (let i = 1; i < 20; i++) for (let j = 1; j < 20; j++) {
                   const e = document.elementFromPoint(x0 + w * i / 20, y0 + h * j / 20);
                   if (e && e.tagName === 'CANVAS') n++; }
                 return n / 361; }""",
            [canvas["x"], canvas["y"], canvas["width"], canvas["height"]])
        assert visible > 0.3, f"only {visible:.0%} of the 3-D view is uncovered"
        # the phone copy is live: a new picture several times in 2.5 s
        sent, start_s = dict(demo_app.page.viewers.get(client_id).camera.sent_images), \
            time.monotonic()
        assert _changes(_sources(lambda: _phone_source(page))) >= 3, \
            "the phone image is not refreshed"
        # ... while the docked image behind its folded bar is sent at most once a second
        now = demo_app.page.viewers.get(client_id).camera.sent_images
        elapsed_s = time.monotonic() - start_s
        assert now["docked"] - sent["docked"] <= elapsed_s + 1, \
            f"a phone is sent the docked image every frame: {now} from {sent} in {elapsed_s} s"
        assert now["phone"] - sent["phone"] >= 2 * (now["docked"] - sent["docked"])
    finally:
        page.close()


@pytest.mark.parametrize("width,height", [(1600, 1000), (1280, 720)])
def test_on_a_desktop_the_camera_is_the_large_docked_view(demo_app, browser, width,
                                                          height) -> None:
    before = set(demo_app.server.get_clients())
    page = _open(browser, demo_app, width, height)
    try:
        (client_id,) = set(demo_app.server.get_clients()) - before
        image = _docked_image(page)
        image.wait_for(timeout=20000)
        _wait(lambda: (image.bounding_box() or {"width": 0})["width"] >= 400,
              what="a large docked camera image")
        assert _inside(image.bounding_box(), width, height)
        assert not page.locator(PHONE_IMAGE).is_visible(), "the phone copy shows on a desktop"
        assert _inside(page.get_by_role("button", name=ESTOP).bounding_box(), width, height)
        # the hidden phone copy is sent at most once a second while the docked one moves
        camera = demo_app.page.viewers.get(client_id).camera
        sent, start_s = dict(camera.sent_images), time.monotonic()
        seen = _sources(lambda: image.evaluate(_FINGERPRINT))
        now, elapsed_s = camera.sent_images, time.monotonic() - start_s
        assert _changes(seen) >= 3, "the docked image is stale"
        assert now["phone"] - sent["phone"] <= elapsed_s + 1, \
            f"a desktop is sent the phone copy every frame: {now} from {sent} in {elapsed_s} s"
        assert now["docked"] - sent["docked"] >= 2 * (now["phone"] - sent["phone"])
        if width == 1600:
            # turned to a phone's size, the page gets the phone copy live within a moment ...
            page.set_viewport_size({"width": 390, "height": 844})
            _wait(lambda: page.locator(PHONE_IMAGE).is_visible(), what="the phone copy")
            assert _changes(_sources(lambda: _phone_source(page), enough=3)) >= 3, \
                "the phone copy is stale"
            # ... a tiny landscape window (judged a desktop, shown the phone copy by the
            # page's CSS) still has a live picture in it, if a slow one ...
            page.set_viewport_size({"width": 560, "height": 320})
            _wait(lambda: page.locator(PHONE_IMAGE).is_visible(), what="the phone copy")
            _wait(lambda: camera.layout is Layout.DESKTOP, what="the page judged a desktop")
            judged = camera.sent_images["phone"]  # the images sent before land first
            _wait(lambda: camera.sent_images["phone"] > judged, what="a copy sent since")
            assert _changes(_sources(lambda: _phone_source(page), 3.5, enough=1)) >= 1, \
                "the phone copy of a misjudged page is frozen"
            # ... and back at a desktop's size, the docked image again
            page.set_viewport_size({"width": width, "height": height})
            _wait(lambda: not page.locator(PHONE_IMAGE).is_visible(),
                  what="the phone copy hidden")
            _wait(lambda: (image.bounding_box() or {"width": 0})["width"] >= 400,
                  what="the large docked camera image back")
    finally:
        page.close()


def _received(image) -> bytes:
    """The image the page shows in ``image`` (an ``<img>`` locator) at its own resolution,
    as PNG: the pixels this viewer received, copied out of the decoded ``<img>`` (read
    again while it is caught between two frames, not yet decoded)."""
    data = wait_until(lambda: image.evaluate("""e => {
            if (!e.complete || !e.naturalWidth) return '';
            const c = document.createElement('canvas');
            c.width = e.naturalWidth; c.height = e.naturalHeight;
            c.getContext('2d').drawImage(e, 0, 0);
            return c.toDataURL('image/png').split(',')[1] || ''; }"""), 1.0,
        "the camera image loaded")
    return base64.b64decode(data)


def _blue_fraction(png: bytes) -> float:
    """Share of pixels of W's outline colour (BGR ≈ (220, 90, 30)) in an image."""
    image = cv2.imdecode(np.frombuffer(png, np.uint8), cv2.IMREAD_COLOR).astype(int)
    b, g, r = image[..., 0], image[..., 1], image[..., 2]
    return float(np.mean((b > 160) & (b - r > 110) & (b - g > 70)))


def _legend_darkness(png: bytes) -> float:
    """Mean grey level of the legend's corner (bottom left) of an image."""
    image = cv2.imdecode(np.frombuffer(png, np.uint8), cv2.IMREAD_GRAYSCALE)
    h, w = image.shape
    return float(image[int(h * 0.85):h - 6, 6:int(w * 0.15)].mean())


def _take_control(page, app) -> None:
    page.get_by_role("button", name="Take control").click()
    _wait(lambda: app.arbiter.holder is not None, what="control taken")


def test_each_viewer_switches_its_own_overlays(demo_app, browser) -> None:
    app = demo_app
    first, second = (_open(browser, app, 1280, 720) for _ in range(2))
    try:
        _take_control(first, app)
        images = [_docked_image(p) for p in (first, second)]
        for image in images:
            _wait(lambda i=image: (i.bounding_box() or {"width": 0})["width"] >= 400,
                  what="camera image")
        before = [_blue_fraction(_received(i)) for i in images]
        assert min(before) > 0.002, f"no W outline drawn: {before}"
        # the second viewer, who does not hold control, turns two of its overlays off
        second.get_by_text("Show", exact=True).click()
        for label in ("Workspace outline (W)", "Gesture legend"):
            box = second.get_by_role("checkbox", name=label)
            box.wait_for(timeout=10000)
            assert box.is_enabled(), f"{label} is disabled for a viewer"
            box.uncheck()
        assert second.get_by_role("checkbox", name="Camera image on W (3-D)").is_disabled()
        def both_gone() -> bool:
            """The second viewer's image without its outline and without the legend box
            (one switch after the other: a frame may come between them)."""
            second_image, first_image = _received(images[1]), _received(images[0])
            return (_blue_fraction(second_image) < 0.2 * before[1]
                    and _legend_darkness(first_image) < _legend_darkness(second_image) - 15)
        _wait(both_gone, what="the second viewer's outline and legend gone")
        shots = [_received(i) for i in images]
        assert _blue_fraction(shots[0]) > 0.5 * before[0], "the first viewer lost its outline"
        assert _blue_fraction(shots[1]) < 0.2 * before[1], "the second viewer's outline is back"
        assert _legend_darkness(shots[0]) < _legend_darkness(shots[1]) - 15, \
            "the legend box is not only on the first viewer's image"
        # two overlay sets: each frame drawn at most twice, however many viewers look
        renders, seq = app.page.camera.frames.renders, app.pipeline.snapshot().seq
        _wait(lambda: app.pipeline.snapshot().seq - seq > 3, what="frames processed")
        frames = app.pipeline.snapshot().seq - seq
        assert app.page.camera.frames.renders - renders <= 2 * (frames + 1)
    finally:
        if app.arbiter.holder is not None:
            app.arbiter.release_viewer(int(app.arbiter.holder.ident), "test over")
        first.close()
        second.close()


def test_the_wizard_steps_that_need_the_demo_board_hold_it(demo_app, browser) -> None:
    """No separate "Demo board" folder: step 1 holds the board up to the camera (captured
    twice, at two poses), step 2 lays it on the table (detected), step 3 takes it away."""
    from playwright.sync_api import expect

    app = demo_app
    source = app.pipeline.source
    page = _open(browser, app, 1280, 720)

    def press_until(button: str, text: str, tries: int = 3) -> None:
        """Press ``button`` until ``text`` shows (the demo's hand or a slow frame may spoil
        a try, as for a user)."""
        for attempt in range(tries):
            page.get_by_role("button", name=button, exact=True).click()
            try:
                expect(page.get_by_text(text).first).to_be_visible(timeout=8000)
                return
            except AssertionError:
                if attempt == tries - 1:
                    raise

    def next_frames() -> None:
        """Wait for the demo to draw two new frames (the board just changed)."""
        index = source.latest().index
        _wait(lambda: source.latest().index >= index + 2, what="new demo frames")
    try:
        _take_control(page, app)
        page.get_by_role("tab", name="Calibration").click()
        held = page.get_by_role("checkbox", name="Demo: hold the board up to the camera")
        held.wait_for(timeout=20000)
        assert page.get_by_text("Demo board", exact=True).count() == 0
        held.check()
        _wait(lambda: not source.show_hand and source._overlays, what="board held up")
        next_frames()
        press_until("Capture view", "Captured view 1")
        page.get_by_role("button", name="Demo: next board pose").click()
        next_frames()
        press_until("Capture view", "Captured view 2")
        page.get_by_role("button", name="2 Plane H").click()
        on_table = page.get_by_role("checkbox", name="Demo: lay the board on the table")
        on_table.wait_for(timeout=20000)
        _wait(lambda: source.show_hand and not source._overlays, what="step 1's board away")
        expect(held).to_be_hidden()  # the page draws the step change on its next frame
        on_table.check()
        _wait(lambda: source._overlays, what="board on the table")
        next_frames()
        press_until("Detect board on table", "Done: plane fitted", tries=6)
        page.get_by_role("button", name="3 Robot W→R").click()
        _wait(lambda: not source._overlays, what="step 2's board away")
        expect(on_table).to_be_hidden()
    finally:
        app.wizard.show_step(0)
        if app.arbiter.holder is not None:
            app.arbiter.release_viewer(int(app.arbiter.holder.ident), "test over")
        page.close()
