"""A bind other than 127.0.0.1 needs the per-launch key on both ports (the app bound to
127.0.0.2: Linux routes all of 127.0.0.0/8 to the loopback interface)."""

from __future__ import annotations

import http.client
import subprocess
import sys
import time
from urllib.parse import urlparse

import pytest
from apphelpers import make_app
from conftest import REPO_ROOT, free_port
from websockets.exceptions import InvalidStatus
from websockets.sync.client import connect


@pytest.fixture(scope="module")
def app():
    app = make_app(host="127.0.0.2", robot_shapes=True)  # the key is under test
    yield app
    app.stop()


def _get(url: str, path: str, headers: dict[str, str] | None = None):
    parsed = urlparse(url)
    conn = http.client.HTTPConnection(parsed.hostname, parsed.port, timeout=10)
    try:
        conn.request("GET", path, headers=headers or {})
        response = conn.getresponse()
        return response.status, response.getheader("Set-Cookie"), response.read()
    finally:
        conn.close()


def test_without_the_key_only_the_needs_its_key_page(app) -> None:
    key = app.policy.key
    assert key is not None and app.key_query == f"?key={key.secret}"
    for url, path in ((app.url, "/"), (app.api_url, "/assets/capture.html")):
        status, _, body = _get(url, path)
        assert status == 403 and b"needs its key" in body
        assert key.secret.encode() not in body
        assert _get(url, path + "?key=wrong")[0] == 403
    status, _, body = _get(app.api_url, "/api/state")
    assert status == 403 and b"key" in body
    with pytest.raises(InvalidStatus):
        connect(f"ws://127.0.0.2:{urlparse(app.url).port}",
                origin=f"http://127.0.0.2:{urlparse(app.url).port}", open_timeout=5)


def test_the_printed_url_sets_a_cookie_that_opens_both_ports(app) -> None:
    key = app.policy.key
    status, cookie, body = _get(app.url, "/" + app.key_query)
    assert status == 200 and b"<html" in body.lower()
    assert cookie.startswith(f"{key.cookie_name}={key.secret}") and "HttpOnly" in cookie
    jar = {"Cookie": cookie.split(";")[0]}
    assert _get(app.url, "/", jar)[0] == 200
    assert _get(app.api_url, "/api/state", jar)[0] == 200
    assert _get(app.api_url, "/api/state", {"X-Handsfree-Key": key.secret})[0] == 200
    port = urlparse(app.url).port
    with connect(f"ws://127.0.0.2:{port}", origin=f"http://127.0.0.2:{port}",
                 additional_headers=jar, open_timeout=5, max_size=None):
        pass


@pytest.mark.slow
def test_the_start_up_message_says_who_can_reach_it_and_prints_the_key() -> None:
    port, api_port, estop_port = free_port(), free_port(), free_port()
    proc = subprocess.Popen(
        [sys.executable, "-m", "app.cli", "--host", "127.0.0.2", "--port", str(port),
         "--api-port", str(api_port), "--estop-port", str(estop_port), "--source", "demo"],
        cwd=REPO_ROOT,
        stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    try:
        lines = []
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline:
            lines.append(proc.stdout.readline())
            if "Press Ctrl-C" in lines[-1]:
                break
        out = "".join(lines)
        assert f"http://127.0.0.2:{port}/?key=" in out
        assert "this machine only (127.0.0.2)" in out and "key" in out
    finally:
        proc.terminate()
        proc.wait(timeout=20)


def test_a_lan_bind_warns_who_can_reach_it() -> None:
    from app.ui.serve import exposure_message

    assert "WARNING" in exposure_message("0.0.0.0", "?key=abc")
    assert "every network interface" in exposure_message("0.0.0.0", "?key=abc")
    assert "no key" in exposure_message("127.0.0.1", "")
