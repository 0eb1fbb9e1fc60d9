"""Screenshots of the operator page's main states, for the README (not a test).

Run from the repository root: ``python tests/ui/page_screenshots.py docs/img``. Starts the
demo app on free loopback ports and drives Debian's Chromium; each PNG is scaled to half
size so the files stay small. The 3-D view is drawn as a browser with a GPU draws it
(``--scene-quality full``: headless Chromium's software WebGL would get the light scene).
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

import cv2
import numpy as np

sys.path[:0] = [str(Path(__file__).resolve().parent), str(Path(__file__).resolve().parents[1])]

from apphelpers import make_app  # noqa: E402
from conftest import CHROMIUM_ARGS, new_page  # noqa: E402


def _save(page, path: Path, scale: float = 0.5) -> None:
    image = cv2.imdecode(np.frombuffer(page.screenshot(), np.uint8), cv2.IMREAD_COLOR)
    small = cv2.resize(image, None, fx=scale, fy=scale, interpolation=cv2.INTER_AREA)
    cv2.imwrite(str(path), small, [cv2.IMWRITE_PNG_COMPRESSION, 9])
    print(path, small.shape[1], "x", small.shape[0], path.stat().st_size // 1024, "KiB")


def _open(browser, app, width: int, height: int, touch: bool = False):
    options = {"is_mobile": True, "has_touch": True} if touch else {}
    # a slow display (5 frames/s): a page redrawing Rethink's meshes in software as fast
    # as it can leaves no time for the screenshot's own frame on a busy machine
    page = new_page(browser, viewport={"width": width, "height": height}, **options)
    page.set_default_timeout(180000)  # Rethink's meshes in software WebGL, on a busy machine
    page.goto(app.url)
    page.get_by_test_id("hf-chip").wait_for()
    time.sleep(5.0)
    for close in page.locator(".mantine-Notification-closeButton").all():
        if close.is_visible():  # any toast the page shows (viser's software-WebGL one is not)
            close.click()
    return page


def main(out: Path) -> None:
    from playwright.sync_api import sync_playwright

    out.mkdir(parents=True, exist_ok=True)
    app = make_app(scene_quality="full")
    try:
        with sync_playwright() as p:
            browser = p.chromium.launch(executable_path="/usr/bin/chromium", args=CHROMIUM_ARGS)
            page = _open(browser, app, 1600, 1000)
            _save(page, out / "page_demo_live.png")
            page.get_by_role("button", name="Take control").click()
            page.get_by_role("checkbox", name="Enable (deadman)").check()
            page.mouse.move(700, 900)  # off the checkbox: its hint would cover the chip
            time.sleep(3.0)
            _save(page, out / "page_in_control.png")
            viewer = _open(browser, app, 1280, 720)  # a second viewer, on the wizard
            viewer.get_by_role("tab", name="Calibration").click()
            viewer.get_by_test_id("hf-view-only").wait_for(timeout=20000)
            time.sleep(1.0)
            _save(viewer, out / "page_calibration_view_only.png")
            viewer.close()
            page.get_by_test_id("hf-control").click()
            page.keyboard.press("Space")
            time.sleep(2.0)
            _save(page, out / "page_estop_latched.png")
            app.teleop.reset()
            page.close()
            app.switch_source("browser")
            page = _open(browser, app, 1280, 720)
            _save(page, out / "page_waiting_for_camera.png")
            page.close()
            app.switch_source("demo")
            page = _open(browser, app, 390, 844, touch=True)
            _save(page, out / "page_phone.png", scale=0.75)
            page.close()
            browser.close()
    finally:
        app.stop()


if __name__ == "__main__":
    main(Path(sys.argv[1] if len(sys.argv) > 1 else "docs/img"))
