"""Step 3's gizmo shows beside the control panel, not behind it: in real headless Chromium
at 1280×720 and 1600×1000, once step 3 opens, the gizmo's centre and the tips of its
arrows, projected through the camera the page itself reports, land on the uncovered 3-D
canvas (the element at each of those points is the canvas, not the panel)."""

from __future__ import annotations

import numpy as np
import pytest
import viser
from apphelpers import PANEL_APP
from conftest import new_page, wait_until

from app.ui.wizard.step_view import GIZMO_AT

pytestmark = [pytest.mark.browser, pytest.mark.slow]

DEMO_APP_KWARGS = PANEL_APP

ARROW_M = 0.15
"""How far the gizmo's arrows reach from its centre [m] (its ``scale``)."""

_CANVAS = """() => { const c = [...document.querySelectorAll('canvas')]
    .map(e => e.getBoundingClientRect())
    .sort((a, b) => b.width * b.height - a.width * a.height)[0];
    return {x: c.x, y: c.y, width: c.width, height: c.height}; }"""
"""The 3-D view's canvas box [CSS px] (the page's largest canvas)."""

_HIT = """([x, y]) => { const e = document.elementFromPoint(x, y);
    return e === null ? null : e.tagName; }"""


def project(camera, points: np.ndarray) -> np.ndarray:
    """(N, 2) fractions of the canvas' width and height (from its top left) at which a
    viser camera (OpenCV axes: x right, y down, z forward) sees ``points`` (N, 3) [m]."""
    R = viser.transforms.SO3(np.asarray(camera.wxyz)).as_matrix()
    p = (np.asarray(points, float) - np.asarray(camera.position)) @ R
    assert np.all(p[:, 2] > 0), "the gizmo is behind the camera"
    tan_v = np.tan(camera.fov / 2)
    x = p[:, 0] / p[:, 2] / (tan_v * camera.aspect)
    y = p[:, 1] / p[:, 2] / tan_v
    return np.column_stack([(x + 1) / 2, (y + 1) / 2])


@pytest.mark.parametrize("viewport", [{"width": 1280, "height": 720},
                                      {"width": 1600, "height": 1000}])
def test_step_3_turns_the_view_to_the_gizmo_beside_the_panel(demo_app, browser, viewport):
    app = demo_app
    page = new_page(browser, viewport=viewport)
    try:
        page.goto(app.url)
        page.get_by_role("button", name="Take control").click(timeout=90000)
        holder = wait_until(lambda: app.arbiter.holder, 30, "control taken")
        client = app.server.get_clients()[int(holder.ident)]
        page.get_by_role("tab", name="Calibration").click()
        page.get_by_role("button", name="3 Robot W→R").click()
        wait_until(lambda: app.wizard.step == 2, 30, "step 3 open")
        (gizmo_name,) = app.wizard.robot.scene_controls
        gizmo = np.asarray(app.wizard.robot._gizmo.position, float)
        assert gizmo_name.endswith("tool_target")
        # the page moved its camera and says so: its own report sees the gizmo at GIZMO_AT
        wait_until(lambda: np.allclose(project(client.camera, gizmo[None])[0], GIZMO_AT,
                                       atol=0.02), 60, "the page's camera turned to the gizmo")
        canvas = page.evaluate(_CANVAS)
        tips = gizmo + np.vstack([np.zeros(3), ARROW_M * np.eye(3)])
        for (fx, fy), what in zip(project(client.camera, tips),
                                  ("centre", "x tip", "y tip", "z tip")):
            x = canvas["x"] + fx * canvas["width"]
            y = canvas["y"] + fy * canvas["height"]
            assert 0 <= x < viewport["width"] and 0 <= y < viewport["height"], (what, x, y)
            assert page.evaluate(_HIT, [x, y]) == "CANVAS", \
                f"the gizmo's {what} at ({x:.0f}, {y:.0f}) px is covered ({viewport})"
    finally:
        if app.arbiter.holder is not None:
            app.arbiter.release_viewer(int(app.arbiter.holder.ident), "test over")
        app.wizard.show_step(0)
        page.close()
