"""The page in headless Chromium's software WebGL (SwiftShader) at 1280x720, as a user
runs it (the demo, Rethink's meshes when cached): its frame rate and the time from an
E-STOP click to the chip and to the 3-D view's next frame, with ``--scene-quality full``
forced (before) and with the default ``auto`` (after: the light scene, no antialiasing,
half the pixels), measured by ``app.bench.page.measure_page`` and printed with the load.

The goal, at least :data:`GOAL_FPS` frames/s and under :data:`GOAL_CLICK_MS` from a click
to its effect, is asserted when the machine is quiet (1-minute load under
:data:`QUIET_LOAD` before and after). On a busy machine (in CI the other worker's
Chromium and app often keep the load near 10 on 2 cores) absolute figures say more about
the load than about the page, so there the test asserts what auto changes against full in
the same run (frame rate, click → chip) and loose floors, :data:`BUSY_FPS` and
:data:`BUSY_CLICK_MS`, and says the figures are not quiet.
"""

from __future__ import annotations

import os
from statistics import median

import pytest
from apphelpers import make_app

from app.bench.page import HEADER, figures_row, measure_page
from app.bench.stats import markdown_table

pytestmark = [pytest.mark.browser, pytest.mark.slow]

GOAL_FPS = 10.0
"""Page frames a second under auto, quiet [frames/s]."""
GOAL_CLICK_MS = 500.0
"""Click → chip and click → 3-D under auto, quiet [ms]."""
QUIET_LOAD = 1.5
"""1-minute load average under which the machine is quiet (2 cores)."""
BUSY_FPS = 1.5
"""Page frames a second under auto on a busy machine [frames/s] (3.8 measured at load 11)."""
BUSY_CLICK_MS = 3000.0
"""Click → effect under auto on a busy machine [ms]."""


def _measure(browser, quality: str, seconds: float, clicks: int):
    app = make_app(scene_quality=quality)
    try:
        return measure_page(browser, app, seconds=seconds, clicks=clicks, timeout_s=300.0)
    finally:
        app.stop()


@pytest.mark.timeout(900)  # two pages of software WebGL; the full one loads slowly
def test_auto_reaches_the_goal_in_software_webgl_where_full_does_not(browser) -> None:
    load_before = os.getloadavg()[0]
    after = _measure(browser, "auto", seconds=4.0, clicks=2)
    before = _measure(browser, "full", seconds=3.0, clicks=1)
    load_after = os.getloadavg()[0]
    quiet = max(load_before, load_after) < QUIET_LOAD
    print(f"\nload average {load_before:.2f} -> {load_after:.2f} "
          f"({'quiet' if quiet else 'NOT QUIET'})\n"
          + markdown_table(HEADER, [figures_row(before), figures_row(after)]))
    assert before.chosen == "full"
    assert after.chosen == "light", "auto keeps a software renderer on the light scene"
    assert after.fps > 2 * before.fps
    assert median(after.click_chip_ms) < median(before.click_chip_ms) / 2
    fps, click_ms = (GOAL_FPS, GOAL_CLICK_MS) if quiet else (BUSY_FPS, BUSY_CLICK_MS)
    assert after.fps >= fps
    assert max(after.click_chip_ms) < click_ms and max(after.click_3d_ms) < click_ms
