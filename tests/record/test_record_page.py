"""The page's Record / Stop & save / Discard in real headless Chromium: controller only."""

from __future__ import annotations

import json
from functools import partial

import pytest
from conftest import free_port, new_page, wait_until, without_robot_meshes

pytestmark = [pytest.mark.browser, pytest.mark.slow]

_wait = partial(wait_until, timeout_s=20.0, poll_s=0.1)


def test_record_buttons_save_and_discard_for_the_controller_only(tmp_path, browser):
    from app.config import AppConfig, ServerConfig, SourceConfig
    from app.ui import TeleopApp
    from app.ui.page.record_panel import RecordControls

    root = tmp_path / "ds"
    with without_robot_meshes():  # the panel is under test, not the meshes
        app = TeleopApp(AppConfig(server=ServerConfig(port=free_port(), api_port=free_port(), estop_port=0,
                                                      scene_quality="light"),
                                  source=SourceConfig(spec="demo"), dataset=root))
        app.start()
    try:
        page = new_page(browser, viewport={"width": 1200, "height": 900})
        try:
            page.goto(app.url)
            page.get_by_text("Not recording", exact=False).first.wait_for(timeout=30000)
            task = page.locator("label", has_text="Task").locator(  # viser's label has no for=
                "xpath=ancestor::div[contains(@class, 'mantine-Flex-root')][1]//input")
            buttons = [page.get_by_role("button", name=name, exact=True)
                       for name in ("Record", "Stop & save", "Discard")]
            # a viewer without control sees the task and every button disabled
            for widget in (task, *buttons):
                assert widget.is_disabled()

            page.get_by_role("button", name="Take control").click()
            _wait(lambda: app.arbiter.holder is not None, what="control taken")
            _wait(lambda: task.is_enabled() and buttons[0].is_enabled(), what="Record enabled")
            assert buttons[1].is_disabled() and buttons[2].is_disabled()  # nothing to stop
            viewer = app.page.viewers.get(int(app.arbiter.holder.ident))
            mine = viewer.part(RecordControls)
            task.fill("pick the red cube")
            task.press("Enter")
            _wait(lambda: mine.task.value == "pick the red cube", what="task set")
            page.get_by_role("button", name="Record", exact=True).click()
            _wait(lambda: app.episode_recorder.status.recording, what="recording")
            assert app.episode_recorder.status.task == "pick the red cube"
            page.get_by_text("Recording episode 0", exact=False).first.wait_for(timeout=10000)
            _wait(lambda: buttons[0].is_disabled() and buttons[1].is_enabled(),
                  what="Stop & save enabled while recording")
            _wait(lambda: app.episode_recorder.status.frames >= 15, what="frames recorded")
            page.get_by_role("button", name="Stop & save").click()
            _wait(lambda: (root / "meta/info.json").is_file(), what="episode saved")
            page.get_by_text("Episodes saved this session: 1", exact=False).first.wait_for(
                timeout=10000)

            page.get_by_role("button", name="Record", exact=True).click()
            _wait(lambda: app.episode_recorder.status.recording, what="recording again")
            _wait(lambda: app.episode_recorder.status.frames >= 3 and buttons[2].is_enabled(),
                  what="frames to discard, and Discard enabled")
            page.get_by_role("button", name="Discard").click()
            _wait(lambda: not app.episode_recorder.status.recording, what="discarded")
            assert app.episode_recorder.drain(20)
        finally:
            page.close()
    finally:
        app.stop()
    info = json.loads((root / "meta/info.json").read_text())
    assert info["total_episodes"] == 1 and not (root / ".staging").exists()
