"""E-STOP and the state chip never leave the screen: in real headless Chromium at desktop,
laptop and phone (touch) sizes, with every tab scrolled to its bottom and after trying to
minimize the panel, both are inside the viewport, on top (nothing the page draws covers
their centre) and the E-STOP, clicked where it is then, latches the e-stop.

The tests take their page from ``OnePage``: the phone's touch page first (the reach test
needs it as opened), then one desktop page resized from size to size, each put back as
opened between tests (``apphelpers.back_to_start``)."""

from __future__ import annotations

import pytest
from apphelpers import ESTOP, PANEL_APP, PHONE
from conftest import settled_box, wait_until

pytestmark = pytest.mark.browser

DEMO_APP_KWARGS = PANEL_APP

SIZES = [(PHONE, True), ({"width": 1600, "height": 1000}, False),
         ({"width": 1280, "height": 720}, False)]

_ON_TOP = """e => { const r = e.getBoundingClientRect();
    const hit = document.elementFromPoint(r.x + r.width / 2, r.y + r.height / 2);
    return {x: r.x, y: r.y, width: r.width, height: r.height,
            onTop: hit !== null && e.contains(hit)}; }"""
"""The element's box [CSS px] and whether its centre is the element (or inside it), i.e.
whether a click there reaches it."""

_SCROLL_TO_BOTTOM = """() => { const areas = document.querySelectorAll(
        '[data-scrollarea-viewport], .mantine-ScrollArea-viewport');
    for (const a of areas) a.scrollTop = a.scrollHeight;
    window.scrollTo(0, document.body.scrollHeight);
    return areas.length; }"""
"""Every scrolling area of the page (the panel's, the sheet's) to its bottom."""


def assert_in_view_and_on_top(page, viewport: dict, where: str) -> dict:
    """E-STOP and the chip inside ``viewport`` and reachable; returns the E-STOP's box."""
    boxes = {}
    for name, locator in (("E-STOP", page.get_by_role("button", name=ESTOP)),
                          ("chip", page.get_by_test_id("hf-chip"))):
        assert locator.count() == 1, f"{where}: the {name} is gone from the page"
        box = locator.evaluate(_ON_TOP)
        assert box["width"] > 0 and box["height"] > 0, f"{where}: the {name} is hidden"
        assert 0 <= box["x"] and box["x"] + box["width"] <= viewport["width"], (where, name, box)
        assert 0 <= box["y"] and box["y"] + box["height"] <= viewport["height"], (where, name, box)
        assert box["onTop"], f"{where}: something covers the {name} ({box})"
        boxes[name] = box
    return boxes["E-STOP"]


def _try_to_minimize(page, touch: bool) -> None:
    """What a user does to fold the panel away: a click on its header (a floating window
    minimizes on one; the phone's sheet folds) and on its minimize control, if shown."""
    if touch:
        header = page.get_by_text("Hands-Free", exact=True).first
    else:
        header = page.locator("[data-dock-unmergeable-header]").first
    box = header.bounding_box()
    assert box is not None, "the panel's header is not on the page"
    page.mouse.click(box["x"] + 20, box["y"] + box["height"] / 2)
    minimize = page.locator("[data-dock-minimize]")
    for i in range(minimize.count()):
        if minimize.nth(i).is_visible():
            minimize.nth(i).click()
    page.wait_for_timeout(1000)


def test_on_a_phone_estop_take_control_and_enable_are_in_reach_together(demo_app,
                                                                         pages) -> None:
    """At 390×844 (touch), as opened and without any scrolling: the panel spans the
    phone's width, and E-STOP, Take control and Enable (deadman) are all inside the screen
    and on top; tapped where they are, Take control and Enable work and E-STOP stays (the
    module's first page: nothing was done on it before)."""
    app = demo_app
    page = pages.get(PHONE, touch=True)
    try:
        take = page.get_by_role("button", name="Take control")
        enable = page.get_by_role("checkbox", name="Enable (deadman)")
        estop = assert_in_view_and_on_top(page, PHONE, "as opened")
        assert estop["width"] >= 0.85 * PHONE["width"], f"the panel is narrow: {estop}"
        boxes = {}
        for name, locator in (("Take control", take), ("Enable", enable)):
            box = locator.evaluate(_ON_TOP)
            assert 0 <= box["y"] and box["y"] + box["height"] <= PHONE["height"], (name, box)
            assert 0 <= box["x"] and box["x"] + box["width"] <= PHONE["width"], (name, box)
            boxes[name] = box
        assert boxes["Take control"]["onTop"], f"something covers Take control: {boxes}"
        assert page.evaluate("window.scrollY") == 0
        page.touchscreen.tap(boxes["Take control"]["x"] + boxes["Take control"]["width"] / 2,
                             boxes["Take control"]["y"] + boxes["Take control"]["height"] / 2)
        wait_until(lambda: app.arbiter.holder is not None, timeout_s=20, what="control taken")
        enable.wait_for(timeout=20000)
        wait_until(lambda: enable.is_enabled(), timeout_s=20, what="Enable usable")
        box = settled_box(lambda: enable.evaluate(_ON_TOP))
        assert box["onTop"] and box["y"] + box["height"] <= PHONE["height"], box
        page.touchscreen.tap(box["x"] + box["width"] / 2, box["y"] + box["height"] / 2)
        wait_until(lambda: app.robot.enabled, timeout_s=20, what="Enable ticked by a tap")
        assert page.evaluate("window.scrollY") == 0

        def in_reach() -> bool:  # the chip is redrawn as its state changes: let it settle
            try:
                assert_in_view_and_on_top(page, PHONE, "in control, enabled")
            except AssertionError:
                return False
            return True
        wait_until(in_reach, timeout_s=10, what="E-STOP and the chip in reach once enabled")
    finally:
        app.teleop.set_enabled(False)
        if app.arbiter.holder is not None:
            app.arbiter.release_viewer(int(app.arbiter.holder.ident), "test over")


@pytest.mark.parametrize("viewport,touch", SIZES, ids=["390x844-touch", "1600x1000", "1280x720"])
def test_estop_and_chip_stay_on_screen_and_clickable(demo_app, pages, viewport, touch) -> None:
    app = demo_app
    page = pages.get(viewport, touch)
    try:
        assert_in_view_and_on_top(page, viewport, "as opened")
        page.get_by_text("Show", exact=True).click()  # open: the longest Teleop tab
        for tab in ("Teleop", "Calibration"):
            page.get_by_role("tab", name=tab).click()
            page.wait_for_timeout(500)
            assert page.evaluate(_SCROLL_TO_BOTTOM) > 0, "no scrolling area found"
            page.wait_for_timeout(500)
            assert_in_view_and_on_top(page, viewport, f"{tab} tab scrolled to the bottom")
        _try_to_minimize(page, touch)
        box = assert_in_view_and_on_top(page, viewport, "after trying to minimize the panel")
        assert not app.controller.state.estop
        page.mouse.click(box["x"] + box["width"] / 2, box["y"] + box["height"] / 2)
        wait_until(lambda: app.controller.state.estop, timeout_s=5,
                   what="the e-stop latched by a click on the pinned E-STOP")
    finally:
        app.teleop.reset()
        app.wizard.show_step(0)
