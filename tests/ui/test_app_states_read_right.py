"""The safety bar reads right, in real headless Chromium: its status lines are never cut
off (1280x720 and a 390x844 touch phone, in every state), the chip tells the one who
pressed E-STOP "pressed by you" and the others who did, Enable unticks as soon as the
server drops the deadman, the Space hint shows only where there is a keyboard, and
without --dataset the Teleop tab says how to turn recording on.

The tests take their page from ``OnePage`` (the phone's first, then one desktop page);
the E-STOP's other viewer has its own."""

from __future__ import annotations

import re
from functools import partial

import pytest
from apphelpers import ESTOP, PANEL_APP, PHONE, open_page
from conftest import wait_until

pytestmark = pytest.mark.browser

DEMO_APP_KWARGS = PANEL_APP

_wait = partial(wait_until, timeout_s=20.0)

_CUT = """() => ['hf-chip', 'hf-chip-detail', 'hf-control'].flatMap(id => {
    const e = document.querySelector(`[data-testid=${id}]`);
    if (e === null) return [id + ' missing'];
    return (e.scrollWidth > e.clientWidth + 1 || e.scrollHeight > e.clientHeight + 1)
        ? [`${id}: "${e.innerText}" needs ${e.scrollWidth}x${e.scrollHeight}, `
           + `has ${e.clientWidth}x${e.clientHeight}`] : []; })"""
"""The bar's texts that do not fit their box (cut off or hidden), each in words."""

_SPACE_HINT = """() => getComputedStyle(document.querySelector(
    'button:has(svg.icon-tabler-alert-octagon-filled) .mantine-Button-label'), '::after').content"""


def _chip(page) -> str:
    return page.get_by_test_id("hf-chip").inner_text().strip()


def _detail(page) -> str:
    return page.get_by_test_id("hf-chip-detail").inner_text().strip()


def _release(app) -> None:
    holder = app.arbiter.holder
    if holder is not None and holder.kind == "viser":
        app.arbiter.release_viewer(int(holder.ident), "test over")


def _each_state_fits(app, page, where: str) -> None:
    """Walk DISABLED, LIVE / HOLD, E-STOP LATCHED and the control lines; every text fits."""
    checks = []

    def check(state: str) -> None:
        page.wait_for_timeout(300)
        checks.append((state, page.evaluate(_CUT)))
    app.teleop.set_enabled(False)
    _wait(lambda: _chip(page) == "DISABLED", what="DISABLED")
    check("DISABLED, nobody in control")
    app.teleop.set_mode("continuous")
    app.pipeline.source.show_hand = False
    app.teleop.set_enabled(True)
    _wait(lambda: _chip(page) == "HOLD", what="HOLD")
    check("HOLD")
    app.pipeline.source.show_hand = True
    app.teleop.set_mode("discrete")
    page.get_by_role("button", name="Take control").click()
    _wait(lambda: page.get_by_test_id("hf-control").inner_text() == "You are in control",
          what="in control")
    check("in control")
    page.get_by_role("button", name=ESTOP).click()
    _wait(lambda: _chip(page) == "E-STOP LATCHED", what="latched")
    check("E-STOP LATCHED")
    for state, cut in checks:
        assert cut == [], f"{where}, {state}: {cut}"


@pytest.mark.parametrize("viewport,touch", [(PHONE, True), ({"width": 1280, "height": 720}, False)],
                         ids=["390x844-touch", "1280x720"])
def test_no_status_line_is_cut_off(demo_app, pages, viewport, touch) -> None:
    app = demo_app
    page = pages.get(viewport, touch)
    try:
        _each_state_fits(app, page, f"{viewport['width']}x{viewport['height']}")
        hint = page.evaluate(_SPACE_HINT)
        if touch:
            assert "Space" not in hint, f"the Space key is offered on a touch screen ({hint})"
        else:
            assert "(Space)" in hint, f"no Space hint on the desktop ({hint})"
    finally:
        app.pipeline.source.show_hand = True
        app.teleop.set_mode("discrete")
        app.teleop.reset()
        _release(app)


def test_estop_names_you_unticks_enable_and_recording_says_how(demo_app, browser,
                                                                pages) -> None:
    app = demo_app
    size = {"width": 1280, "height": 720}
    presser, other = pages.get(size, False), open_page(browser, app, size, False)
    try:
        assert presser.get_by_text("Recording is off", exact=False).is_visible()
        assert presser.get_by_text("--dataset DIR", exact=False).is_visible()
        presser.get_by_role("button", name="Take control").click()
        enable = presser.get_by_role("checkbox", name="Enable (deadman)")
        _wait(lambda: enable.is_enabled(), what="Enable usable once in control")
        if not enable.is_checked():
            enable.click()
        _wait(lambda: app.teleop.settings()["enabled"], what="deadman on")
        assert enable.is_checked()
        presser.get_by_role("button", name=ESTOP).click()
        _wait(lambda: _chip(presser) == "E-STOP LATCHED", what="latched")
        assert re.fullmatch(r"pressed by you · Reset e-stop to clear", _detail(presser)), \
            _detail(presser)
        _wait(lambda: _chip(other) == "E-STOP LATCHED", what="latched for the other viewer")
        assert re.fullmatch(r"pressed by viewer #\d+ · Reset e-stop to clear", _detail(other)), \
            _detail(other)
        _wait(lambda: not enable.is_checked(), timeout_s=3,
              what="Enable unticked as the e-stop dropped the deadman")
    finally:
        app.teleop.reset()
        _release(app)
        other.close()
