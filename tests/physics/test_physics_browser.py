"""The physics scene's page in real headless Chromium: the Scene folder shows the task, the
grasp indicator while the scripted operator holds the cube, and the success; New episode is
disabled until the viewer takes control, then resets the scene."""

from __future__ import annotations

import sys
from functools import partial
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).parents[1]))
from apphelpers import make_app
from conftest import new_page, wait_until  # noqa: E402

pytestmark = [pytest.mark.browser, pytest.mark.slow]

_wait = partial(wait_until, timeout_s=180.0, poll_s=0.1)


def test_the_scene_folder_shows_the_grasp_and_the_success_and_resets(browser, sawyer_meshes,
                                                                     monkeypatch):
    from app.physics.scripted_operator import OperatorTiming

    # the panel is under test, not Rethink's meshes (software WebGL draws them slowly): the
    # page draws the robot's shapes, while the physics loads its MJCF from the cache
    monkeypatch.setattr("app.robot.display.cached_description", lambda name: None)
    app = make_app(bridge="mujoco", scene_quality="light")
    try:
        page = new_page(browser, viewport={"width": 1200, "height": 900})
        try:
            page.goto(app.url)
            page.get_by_text("put the red cube in the bin", exact=False).first.wait_for(
                timeout=60000)
            new_episode = page.get_by_role("button", name="New episode")
            assert new_episode.is_disabled()                 # a viewer without control
            page.get_by_role("button", name="Take control").click()
            _wait(lambda: app.arbiter.holder is not None, what="control taken")
            _wait(new_episode.is_enabled, what="New episode enabled")
            source = app.pipeline.source
            source.timing = OperatorTiming(done_s=float("inf"))  # no automatic next episode
            app.teleop.set_enabled(True)                     # the deadman, held by the test
            page.get_by_text("holding the red cube", exact=False).first.wait_for(
                timeout=120000)
            page.get_by_text("Success", exact=False).first.wait_for(timeout=120000)
            episode = app.session.physics.state().episode
            new_episode.click()
            _wait(lambda: app.session.physics.state().episode > episode, what="reset")
            page.get_by_text(f"episode {episode + 1}", exact=False).first.wait_for(
                timeout=20000)
        finally:
            page.close()
    finally:
        app.stop()
