"""The physics scene as a user sees it, judged from screenshots of the 3-D view in real
headless Chromium (``--bridge mujoco``, the scripted operator doing the task): the objects
are drawn where the physics has them (their colours found around the projection of their
poses through the page's own camera), the grasped cube's drawing goes up with the arm, the
success shows, and after a recalibration the page draws the table's objects on the new W.

Colours are judged by hue in windows around projected points (software WebGL and the
lights change brightness, not hue); nothing is compared pixel for pixel, nothing reads
text from pixels.
"""

from __future__ import annotations

from dataclasses import replace
from functools import partial

import numpy as np
import pytest
from apphelpers import make_app
from conftest import new_page, wait_until
from viewpixels import (
    canvas_box,
    centroid_near,
    count_near,
    hue_mask,
    panel_box,
    project,
    screenshot,
)

pytestmark = [pytest.mark.browser, pytest.mark.slow]

_wait = partial(wait_until, timeout_s=180.0, poll_s=0.2)
RED, GREEN, YELLOW = 0.0, 135.0, 48.0
"""Hues [deg] of the red cube, the grasped object's green and the yellow cylinder."""
WINDOW_PX = 14
"""Half-side of the window around a projected centre [px] (a 4.5 cm cube is ~25 px)."""
SEEN_PX = 20
"""Pixels of an object's hue in its window that count as drawn there."""


def _drawn(page, camera, p_R, hue: float) -> tuple[int, np.ndarray | None]:
    """(pixels of ``hue`` near the projection of ``p_R``, their centre) in a fresh shot."""
    image = screenshot(page)
    uv = project(camera, canvas_box(page), p_R)[0]
    mask = hue_mask(image, hue)
    return count_near(mask, uv, WINDOW_PX), centroid_near(mask, uv, WINDOW_PX)


def _corners_clear(page, camera, corners_R) -> bool:
    """W's corners project into the canvas, left of the floating panel."""
    canvas, panel = canvas_box(page), panel_box(page)
    uv = project(camera, canvas, corners_R)
    return all(canvas.contains(p, 4.0) and p[0] < panel.x for p in uv)


@pytest.mark.timeout(900)  # a whole pick-and-place drawn in software WebGL, and a rebuild
def test_objects_drawn_where_they_are_move_when_grasped_success_and_a_new_table(
        browser, sawyer_meshes, monkeypatch, tmp_path):
    from app.physics.scripted_operator import OperatorTiming

    # the scene is under test, not Rethink's meshes (software WebGL draws them slowly)
    monkeypatch.setattr("app.robot.display.cached_description", lambda name: None)
    app = make_app(bridge="mujoco", scene_quality="light")
    source = app.pipeline.source
    source.timing = OperatorTiming(done_s=float("inf"))      # no automatic next episode
    physics = app.session.physics
    try:
        page = new_page(browser, viewport={"width": 1280, "height": 720})
        try:
            page.goto(app.url)
            page.get_by_text("put the red cube in the bin", exact=False).first.wait_for(
                timeout=90000)
            camera = _wait(lambda: next((c.camera for c in app.server.get_clients().values()
                                         if c.camera.image_width > 0), None),
                           what="the page's camera")
            corners = np.array([m.position for m in app.scene.handles.markers])
            _wait(lambda: _corners_clear(page, camera, corners), what="W framed beside the panel")

            # 1. drawn where the physics has them; the red is the cube's, not the scene's
            def at_rest() -> bool:
                s = physics.state()
                red, _ = _drawn(page, camera, s.object("red_cube").p_R, RED)
                yellow, _ = _drawn(page, camera, s.object("yellow_cylinder").p_R, YELLOW)
                red_at_cylinder, _ = _drawn(page, camera, s.object("yellow_cylinder").p_R, RED)
                return red >= SEEN_PX and yellow >= SEEN_PX and red_at_cylinder < SEEN_PX // 2
            _wait(at_rest, what="the red cube and the yellow cylinder drawn at their poses")
            rest_R = physics.state().object("red_cube").p_R.copy()
            _, rest_uv = _drawn(page, camera, rest_R, RED)
            assert rest_uv is not None

            # 2. grasped and lifted: the operator's hand then stays open, the arm holds it up
            app.teleop.set_enabled(True)                       # the deadman, held by the test
            ws = physics.world.scene.workspace
            normal = OperatorTiming(done_s=float("inf"))
            still = OperatorTiming(open_s=600.0, done_s=float("inf"))

            def lifted() -> bool:
                s = physics.state()
                idle = app.session.pick_place.state().action is None
                up = ws.to_workspace(s.object("red_cube").p_R)[2] - ws.to_workspace(rest_R)[2]
                if s.grasped == "red_cube":
                    source.timing = still          # after the lift: no move towards the bin
                elif idle:
                    source.timing = normal         # not (or no longer) held: let it try again
                return s.grasped == "red_cube" and idle and up > 0.03
            _wait(lifted, what="the cube lifted in the gripper")

            def drawn_up() -> bool:
                held_R = physics.state().object("red_cube").p_R
                green, uv = _drawn(page, camera, held_R, GREEN)     # the grasped colour
                red_left, _ = _drawn(page, camera, rest_R, RED)
                return (green >= SEEN_PX and uv is not None
                        and np.linalg.norm(uv - rest_uv) > 8.0 and red_left < SEEN_PX // 2)
            _wait(drawn_up, what="the grasped cube drawn lifted, nothing left where it lay")
            assert physics.state().grasped == "red_cube"

            # 3. the place and the success
            source.timing = normal
            page.get_by_text("Success", exact=False).first.wait_for(timeout=180000)
            in_bin_R = physics.state().object("red_cube").p_R
            _wait(lambda: _drawn(page, camera, in_bin_R, RED)[0] >= SEEN_PX // 2,
                  what="the red cube drawn in the bin")

            # 4. a recalibrated W: the table is rebuilt there and the page draws it
            app.teleop.set_enabled(False)
            profile = app.mapper.profile
            T = np.array(profile.robot.T_robot_workspace, float)
            T[:3, 3] += (0.0, 0.06, 0.05)
            app.switch_profile(replace(profile, robot=replace(profile.robot,
                                                               T_robot_workspace=T)))
            if app.session.scene_note:                   # waits for the next episode
                app.session.new_episode()
            _wait(lambda: physics.state().scene.workspace.center_R[2]
                  > ws.center_R[2] + 0.04, what="the table rebuilt on the new W")
            new_corners = np.array([m.position for m in app.scene.handles.markers])
            assert np.allclose(new_corners - corners, (0.0, 0.06, 0.05), atol=1e-6)
            _wait(lambda: _corners_clear(page, camera, new_corners),
                  what="the view following the new W")

            def new_table_drawn() -> bool:
                s = physics.state()
                red, _ = _drawn(page, camera, s.object("red_cube").p_R, RED)
                yellow, _ = _drawn(page, camera, s.object("yellow_cylinder").p_R, YELLOW)
                return red >= SEEN_PX and yellow >= SEEN_PX
            _wait(new_table_drawn, what="the objects drawn on the new table")
        except AssertionError:
            page.screenshot(path=str(tmp_path / "failed.png"))   # to look at
            raise
        finally:
            page.close()
    finally:
        app.stop()
