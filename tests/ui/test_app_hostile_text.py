"""Text that reaches a page is text, in real headless Chromium: a controller's record task
and an error message full of HTML, CSS, script and Markdown reach another viewer's page
as characters; its E-STOP stays visible and clickable and no script runs."""

from __future__ import annotations

from dataclasses import replace

import pytest
from apphelpers import http
from conftest import free_port, new_page, settled_box, wait_until, without_robot_meshes

pytestmark = [pytest.mark.browser, pytest.mark.slow]

HOSTILE = ('pick <style>button,.mantine-Button-root{display:none!important}'
           '*{visibility:hidden!important}</style>'
           '<img src=x onerror="window.__pwned=1">'
           '<iframe srcdoc="<script>parent.__pwned=1</script>"></iframe>'
           ' **bold** [click](javascript:window.__pwned=1) `code` # heading')
ERROR = ('camera <script>window.__pwned=2</script>'
         '<div style="position:fixed;inset:0;z-index:99999;background:#000">covered</div>')


def test_hostile_task_and_error_text_stay_text_and_estop_stays_usable(tmp_path, browser,
                                                                       monkeypatch):
    from app.config import AppConfig, ServerConfig, SourceConfig
    from app.ui import TeleopApp

    with without_robot_meshes():
        app = TeleopApp(AppConfig(server=ServerConfig(port=free_port(), api_port=free_port(), estop_port=0,
                                                      scene_quality="light"),
                                  source=SourceConfig(spec="demo"), dataset=tmp_path / "ds"))
        app.start()
    try:
        real = app.pipeline.snapshot
        monkeypatch.setattr(app.pipeline, "snapshot",
                            lambda: replace(real(), errors=(ERROR,)))
        _, grant = http("POST", f"{app.api_url}/api/control")
        status, body = http("POST", f"{app.api_url}/api/record",
                            {"action": "start", "task": HOSTILE}, token=grant["token"])
        assert status == 200, body
        page = new_page(browser, viewport={"width": 1200, "height": 900})
        try:
            page.goto(app.url)
            page.get_by_text("Recording episode 0", exact=False).first.wait_for(timeout=30000)
            page.get_by_text("<script>window.__pwned=2</script>", exact=False).first.wait_for(
                timeout=10000)
            shown = page.get_by_text("pick <style>", exact=False).first
            assert "**bold** [click](javascript:window.__pwned=1) `code` # heading" in \
                shown.inner_text()
            assert page.evaluate("window.__pwned") is None, "a script from the text ran"
            assert page.locator("iframe, img[src='x'], div:text-is('covered')").count() == 0
            estop = page.get_by_role("button", name="E-STOP (Space)")
            box = settled_box(estop.bounding_box)
            assert box["width"] > 40 and box["height"] > 20
            assert estop.is_visible()
            hit = page.evaluate("([x, y]) => document.elementFromPoint(x, y).closest('button')"
                                "?.innerText", [box["x"] + box["width"] / 2,
                                                box["y"] + box["height"] / 2])
            assert hit is not None and "E-STOP" in hit, f"something covers the E-STOP: {hit}"
            estop.click()
            wait_until(lambda: app.teleop.settings()["estop"], timeout_s=10.0,
                       what="the E-STOP pressed on the page latched")
        finally:
            page.close()
    finally:
        app.stop()
