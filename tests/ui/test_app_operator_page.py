"""The operator's page in real headless Chromium: the safety bar stays put and in view at
desktop, laptop and phone sizes, its chip tells the robot's state, a second viewer sees
the controls disabled, and Space stops the robot.

The tests share one page (``pages``), resized to each test's viewport and put back as
opened after each (``apphelpers.back_to_start``); the second viewer has its own."""

from __future__ import annotations

from functools import partial

import pytest
from apphelpers import ESTOP, PANEL_APP, open_page
from conftest import wait_until

pytestmark = pytest.mark.browser

DEMO_APP_KWARGS = PANEL_APP

VIEWPORTS = [(1600, 1000), (1280, 720), (390, 844)]


_wait = partial(wait_until, timeout_s=20.0)

_BOXES_OVER_3_S = """(button) => new Promise((resolve) => {
    const boxes = [], start = performance.now();
    const sample = () => {
        const r = button.getBoundingClientRect();
        boxes.push({x: r.x, y: r.y, width: r.width, height: r.height});
        if (performance.now() - start >= 3000 && boxes.length >= 13) resolve(boxes);
        else setTimeout(sample, 250);
    };
    sample();
})"""
"""The E-STOP's box in the viewport [CSS px] every 0.25 s for 3 s (13 or more), taken in
the page: one round trip, so the window is 3 s however slowly the 3-D view draws (a
hidden or detached button has a zero box, which the size checks reject)."""


def _sized(pages, width: int, height: int):
    """The module's one page (``pages``), at ``width`` x ``height`` [CSS px]."""
    return pages.get({"width": width, "height": height}, touch=False)


def _chip(page) -> str:
    return page.get_by_test_id("hf-chip").inner_text().strip()


@pytest.mark.parametrize("width,height", VIEWPORTS)
def test_estop_is_in_view_and_never_moves(demo_app, pages, width, height) -> None:
    page = _sized(pages, width, height)
    button = page.get_by_role("button", name=ESTOP)
    demo_app.teleop.set_enabled(True)  # the demo moves the robot and the HUD changes
    _wait(lambda: "follows" in page.get_by_test_id("hf-chip-row").inner_text()
          or _chip(page) == "LIVE", what="the demo live")
    boxes = button.evaluate(_BOXES_OVER_3_S)  # while the demo moves the robot, the HUD changes
    first = boxes[0]
    assert 0 <= first["y"] and first["y"] + first["height"] <= height, "E-STOP below the fold"
    assert 0 <= first["x"] and first["x"] + first["width"] <= width
    assert first["height"] >= 28 and first["width"] >= 200, "E-STOP is not large"
    for box in boxes[1:]:
        assert box == first, f"E-STOP moved: {first} -> {box}"


def test_chip_tells_each_state(demo_app, pages) -> None:
    app = demo_app
    page = _sized(pages, 1280, 720)
    try:
        app.teleop.set_enabled(True)
        _wait(lambda: _chip(page) == "LIVE", what="LIVE")
        app.teleop.set_enabled(False)
        _wait(lambda: _chip(page) == "DISABLED", what="DISABLED")
        assert "deadman off" in page.get_by_test_id("hf-chip-row").inner_text()
        app.teleop.set_enabled(True)
        # continuous mode with nobody in front of the camera: the clutch is off, it holds
        app.teleop.set_mode("continuous")
        app.pipeline.source.show_hand = False
        _wait(lambda: _chip(page) == "HOLD", what="HOLD")
        app.pipeline.source.show_hand = True
        app.teleop.set_mode("discrete")
        app.teleop.estop(by="the test")
        _wait(lambda: _chip(page) == "E-STOP LATCHED", what="E-STOP LATCHED")
        row = page.get_by_test_id("hf-chip-row")
        assert "pressed by the test" in row.inner_text()
        colour = page.get_by_test_id("hf-chip").evaluate("e => getComputedStyle(e).backgroundColor")
        assert colour == "rgb(200, 30, 30)", colour
        app.teleop.reset()  # a reset drops the deadman: the robot waits for Enable
        _wait(lambda: _chip(page) == "DISABLED", what="reset")
    finally:
        app.pipeline.source.show_hand = True
        app.teleop.set_mode("discrete")
        app.teleop.reset()
        app.teleop.set_enabled(True)


def test_a_second_viewer_sees_the_controls_disabled(demo_app, browser, pages) -> None:
    app = demo_app
    first = _sized(pages, 1280, 720)
    second = open_page(browser, app, {"width": 1280, "height": 720}, touch=False)
    try:
        first.get_by_role("button", name="Take control").click()
        _wait(lambda: app.arbiter.holder is not None, what="control taken")
        holder = app.arbiter.holder.label
        _wait(lambda: first.get_by_test_id("hf-control").inner_text() == "You are in control",
              what="the controller told")
        _wait(lambda: first.get_by_role("button", name="Release control").is_visible(),
              what="Take control turned into Release control")  # a GUI update of its own
        _wait(lambda: second.get_by_test_id("hf-control").inner_text()
              == f"Viewing — {holder} has control", what="the viewer told")
        for page, disabled in ((first, False), (second, True)):
            for name in ("Home", "Reset e-stop"):
                _wait(lambda p=page, n=name, d=disabled: p.get_by_role("button", name=n)
                      .is_disabled() == d, what=f"{name} disabled={disabled}")
            enable = page.get_by_role("checkbox", name="Enable (deadman)")
            _wait(lambda e=enable, d=disabled: e.is_disabled() == d, what="Enable state")
        # the other viewer may only ask for control (the controller is told who asks)
        assert second.get_by_role("button", name="Request control").is_enabled()
        # the viewer's E-STOP still works
        assert second.get_by_role("button", name=ESTOP).is_enabled()
        _check_the_wizard_veiled(app, first, second, holder)
        first.get_by_role("button", name="Release control").click()
        _wait(lambda: app.arbiter.holder is None, what="released")
        for page in (first, second):  # nobody in control: the wizard is veiled for both
            _wait(lambda p=page: _veil(p) == "Take control to calibrate.", what="veil")
        first.get_by_role("tab", name="Teleop").click()
        _wait(lambda: first.get_by_role("button", name="Home").is_disabled(), what="Home off")
        _wait(lambda: second.get_by_role("button", name="Take control").is_enabled(),
              what="control free for the second viewer")
    finally:
        app.wizard.show_step(0)
        second.close()


def _veil(page) -> str | None:
    """The view-only line above the wizard, or None when it is not shown."""
    veil = page.get_by_test_id("hf-view-only")
    return veil.inner_text().strip() if veil.count() and veil.is_visible() else None


def _check_the_wizard_veiled(app, first, second, holder: str) -> None:
    """The shared wizard looks disabled to ``second`` and a click there sends nothing;
    ``first`` (in control) uses it."""
    for page in (first, second):
        page.get_by_role("tab", name="Calibration").click()
    _wait(lambda: _veil(second) == f"View only — {holder} has control. Take control to "
          "calibrate.", what="the viewer's veil")
    assert _veil(first) is None
    plane = "2 Plane H"
    button = second.get_by_role("button", name=plane)
    pointer = button.evaluate("b => getComputedStyle(b).pointerEvents")
    assert pointer == "none", f"the viewer's wizard button takes clicks ({pointer})"
    dimmed = button.evaluate("b => { let o = 1; for (let e = b; e; e = e.parentElement) "
                             "o *= Number(getComputedStyle(e).opacity); return o; }")
    assert dimmed < 0.6, f"the viewer's wizard is not dimmed (opacity {dimmed})"
    step, refused = app.wizard.step, app.viser_gate.refused
    box = button.bounding_box()
    assert box is not None
    x, y = box["x"] + box["width"] / 2, box["y"] + box["height"] / 2
    under = second.evaluate("([x, y]) => { const e = document.elementFromPoint(x, y); "
                            "return [e.tagName, getComputedStyle(e).cursor]; }", [x, y])
    assert under[0] != "BUTTON" and under[1] == "not-allowed", under
    second.mouse.click(x, y)
    second.wait_for_timeout(1000)
    assert app.wizard.step == step == 0 and app.viser_gate.refused == refused
    assert second.get_by_text("Press 'Take control' first", exact=False).count() == 0
    first.get_by_role("button", name=plane).click()
    _wait(lambda: app.wizard.step == 1, what="step 2 opened by the controller")
    first.get_by_role("button", name="Detect board on table").wait_for(timeout=20000)


@pytest.mark.parametrize("width,height", [(1280, 720), (390, 844)])
def test_space_presses_the_estop(demo_app, pages, width, height) -> None:
    app = demo_app
    page = _sized(pages, width, height)
    try:
        assert not app.controller.state.estop
        page.get_by_test_id("hf-control").click()  # the page has focus, no button does
        page.keyboard.press("Space")
        _wait(lambda: app.controller.state.estop, timeout_s=5, what="e-stop latched by Space")
        _wait(lambda: _chip(page) == "E-STOP LATCHED", what="chip latched")
        client_ids = list(app.server.get_clients())
        assert any(f"viewer #{c}" in app.controller.state.estop_reason for c in client_ids)
    finally:
        app.teleop.reset()
