"""The page's boot script (``app/ui/page/boot_script.py``): served at the start of the
page's ``<head>``, plain and gzip; in headless Chromium (software WebGL) the default
``auto`` draws the 3-D view without antialiasing at half the pixels, a pixel ratio the
user wrote in the address is kept, and ``full`` is viser's page as it ships."""

from __future__ import annotations

import gzip
import http.client
from urllib.parse import urlparse

import pytest
from apphelpers import make_app
from conftest import new_page, settled_box

from app.errors import ConfigError
from app.ui.page.boot_script import LIGHT_PIXEL_RATIO, boot_html


def _get(url: str, path: str, gzipped: bool) -> tuple[int, bytes]:
    parsed = urlparse(url)
    conn = http.client.HTTPConnection(parsed.hostname, parsed.port, timeout=10)
    try:
        conn.request("GET", path, headers={"Accept-Encoding": "gzip"} if gzipped else {})
        response = conn.getresponse()
        body = response.read()
        assert int(response.getheader("Content-Length")) == len(body)
        if response.getheader("Content-Encoding") == "gzip":
            body = gzip.decompress(body)
        return response.status, body
    finally:
        conn.close()


@pytest.fixture(scope="module")
def apps():
    made = {quality: make_app(robot_shapes=True, scene_quality=quality)
            for quality in ("auto", "full")}
    yield made
    for app in made.values():
        app.stop()


def test_the_page_starts_with_the_boot_script_plain_and_gzip(apps) -> None:
    script = boot_html("auto").encode()
    assert script.startswith(b"<script>")
    for path in ("/", "/index.html", "/?fixedDpr=1"):
        for gzipped in (False, True):
            status, body = _get(apps["auto"].url, path, gzipped)
            assert status == 200
            head = body.index(b"<head>") + len(b"<head>")
            assert body[head:head + len(script)] == script, (path, gzipped)
            assert body.count(script) == 1
    status, full = _get(apps["full"].url, "/", gzipped=True)
    assert status == 200 and b"__hfBoot" not in full, "full: viser's page as it ships"
    assert boot_html("full") == ""
    with pytest.raises(ConfigError, match="--scene-quality"):
        boot_html("fast")


_CANVAS_JS = """() => {
  const canvas = [...document.querySelectorAll('canvas')].find(c => c.width > 0);
  if (!canvas) return null;
  const gl = canvas.getContext('webgl2') || canvas.getContext('webgl');
  return gl === null ? null : {antialias: gl.getContextAttributes().antialias,
      ratio: canvas.width / canvas.clientWidth, url: location.href,
      boot: window.__hfBoot || null};
}"""


def _canvas(browser, url: str) -> dict:
    page = new_page(browser, viewport={"width": 1280, "height": 720})
    try:
        page.goto(url)
        # viser sizes the canvas after creating it: the figures once they hold still
        return settled_box(lambda: page.evaluate(_CANVAS_JS), still_s=1.0, timeout_s=60.0)
    finally:
        page.close()


@pytest.mark.browser
def test_software_webgl_draws_without_antialiasing_at_half_the_pixels(apps, browser) -> None:
    auto = _canvas(browser, apps["auto"].url)
    assert "swiftshader" in auto["boot"]["renderer"].lower() and auto["boot"]["light"]
    assert auto["antialias"] is False
    assert f"fixedDpr={LIGHT_PIXEL_RATIO:g}" in auto["url"]
    assert auto["ratio"] == pytest.approx(LIGHT_PIXEL_RATIO, abs=0.02)
    mine = _canvas(browser, apps["auto"].url + "?fixedDpr=1")
    assert mine["antialias"] is False and mine["ratio"] == pytest.approx(1.0, abs=0.02), \
        "a pixel ratio in the address is the user's and is kept"
    full = _canvas(browser, apps["full"].url)
    assert full["boot"] is None and full["antialias"] is True
    assert "fixedDpr" not in full["url"]
