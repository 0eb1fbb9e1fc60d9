"""The 3-D view's first camera in real headless Chromium (``--bridge mujoco``): at 1600 × 1000,
1280 × 720 and on a 390 × 844 phone, W's corners and the scene's objects project (through
the camera the page reports) into the part of the canvas the control panel leaves clear,
and W's blue corner markers are drawn there (judged from a screenshot, by hue)."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import free_port, new_page, wait_until
from viewpixels import canvas_box, count_near, hue_mask, panel_box, project, screenshot

pytestmark = [pytest.mark.browser, pytest.mark.slow]

W_BLUE = 222.0
"""Hue [deg] of W's outline and corner markers (30, 90, 220)."""


@pytest.fixture(scope="module")
def physics_app(sawyer_meshes):
    from app.config import AppConfig, ServerConfig, SourceConfig
    from app.ui import TeleopApp

    with pytest.MonkeyPatch.context() as mp:
        # the framing is under test, not Rethink's meshes (software WebGL draws them slowly)
        mp.setattr("app.robot.display.cached_description", lambda name: None)
        app = TeleopApp(AppConfig(server=ServerConfig(port=free_port(), api_port=free_port(), estop_port=0,
                                                      scene_quality="light"),
                                  source=SourceConfig(spec="demo"), bridge="mujoco"))
        app.start()
    yield app
    app.stop()


def clear_of_panel(page, uv: np.ndarray) -> bool:
    """Each of ``uv`` (n, 2) [CSS px] on the canvas and off the panel: left of the floating
    panel on a desktop page, above the bottom sheet on a phone."""
    canvas, panel = canvas_box(page), panel_box(page)
    sheet = panel.w >= 0.9 * canvas.w
    return all(canvas.contains(p, 4.0) and (p[1] < panel.y if sheet else p[0] < panel.x)
               for p in uv)


@pytest.mark.timeout(600)  # the page's first load in software WebGL
@pytest.mark.parametrize("width, height", [(1600, 1000), (1280, 720), (390, 844)])
def test_the_first_view_shows_w_and_the_objects_beside_the_panel(browser, physics_app,
                                                                  width, height, tmp_path):
    app = physics_app
    known = set(app.server.get_clients())
    page = new_page(browser, viewport={"width": width, "height": height})
    try:
        page.goto(app.url)
        page.get_by_text("put the red cube in the bin", exact=False).first.wait_for(
            timeout=90000)
        camera = wait_until(lambda: next((c.camera for cid, c in app.server.get_clients().items()
                                          if cid not in known and c.camera.image_width > 0),
                                         None), timeout_s=60, what="the page's camera")
        corners = np.array([m.position for m in app.scene.handles.markers])
        objects = np.array([o.p_R for o in app.session.physics.state().objects])

        def framed() -> bool:
            canvas = canvas_box(page)
            return clear_of_panel(page, project(camera, canvas, corners)) and \
                clear_of_panel(page, project(camera, canvas, objects))
        wait_until(framed, timeout_s=90, poll_s=0.5, what="W and the objects beside the panel")

        def markers_drawn() -> bool:
            uv = project(camera, canvas_box(page), corners)
            blue = hue_mask(screenshot(page), W_BLUE, tol_deg=15, min_sat=0.5)
            return sum(count_near(blue, p, 9) >= 5 for p in uv) >= 3  # one may be behind the arm
        try:
            wait_until(markers_drawn, timeout_s=90, poll_s=0.5, what="W's markers drawn there")
        except AssertionError:
            page.screenshot(path=str(tmp_path / "view.png"))      # to look at
            raise
    finally:
        page.close()
