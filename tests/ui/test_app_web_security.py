"""Host allowlist, Origin checks and cross-site commands on both ports of a running app
(real viser, real tornado, real websocket clients)."""

from __future__ import annotations

import http.client
import socket
from urllib.parse import urlparse

import pytest
from apphelpers import RawViewer, make_app
from conftest import free_port, wait_until
from websockets.exceptions import InvalidStatus
from websockets.sync.client import connect

from app.errors import ConfigError

EVIL = "http://evil.example:8000"


@pytest.fixture(scope="module")
def app():
    app = make_app(allow_hosts=("robot.lab",), allow_origins=("http://dashboard.lab:9000",),
                   robot_shapes=True)
    yield app
    app.stop()


def _request(url: str, method: str = "GET", path: str = "/", body: bytes | None = None,
             headers: dict[str, str] | None = None) -> tuple[int, bytes]:
    parsed = urlparse(url)
    conn = http.client.HTTPConnection(parsed.hostname, parsed.port, timeout=10)
    try:
        conn.request(method, path, body, headers or {})
        response = conn.getresponse()
        return response.status, response.read()
    finally:
        conn.close()


def _port(url: str) -> int:
    return urlparse(url).port


def _press(app, origin: str):
    """Open viser's websocket with ``origin``, press that viewer's own Take control (each
    viewer has its own, ``app.page.viewers``) and return who holds control then (before
    the disconnect releases it)."""
    viewer = RawViewer(app, origin=origin, timeout_s=5.0)
    try:
        viewer.set(viewer.bar.take, True)
        return wait_until(lambda: app.arbiter.holder, 3.0, "control taken by the press")
    finally:
        viewer.close()


def test_a_foreign_host_gets_403_on_both_ports_before_any_handler(app) -> None:
    for url in (app.url, app.api_url):
        status, body = _request(url, headers={"Host": f"evil.example:{_port(url)}"})
        assert status == 403 and b"--allow-host" in body
        for host in (f"127.0.0.1:{_port(url)}", f"localhost:{_port(url)}", "robot.lab"):
            assert _request(url, headers={"Host": host})[0] in (200, 302), host
    status, _ = _request(app.api_url, "POST", "/api/control",
                         headers={"Host": "evil.example"})
    assert status == 403 and app.arbiter.holder is None       # control not taken
    status, _ = _request(app.api_url, "POST", "/api/command", b'{"mode": "continuous"}',
                         {"Host": "evil.example", "Content-Type": "application/json"})
    assert status == 403 and app.teleop.settings()["mode"] == "discrete"


def test_a_foreign_origin_cannot_open_vis_websocket_nor_press_anything(app) -> None:
    with pytest.raises(InvalidStatus) as refused:
        _press(app, EVIL)
    assert refused.value.response.status_code == 403
    assert app.arbiter.holder is None                         # no GUI event reached the app
    holder = _press(app, "http://dashboard.lab:9000")          # --allow-origin
    assert holder is not None and holder.kind == "viser"      # the same press, allowed
    wait_until(lambda: app.arbiter.holder is None, 3.0,       # its disconnect releases it
               "control released by the disconnect")
    own = _press(app, f"http://127.0.0.1:{_port(app.url)}")
    assert own is not None and own.kind == "viser"            # the page's own origin


def test_a_foreign_origin_cannot_open_the_frame_socket(app) -> None:
    url = f"ws://127.0.0.1:{_port(app.api_url)}/ws/frames"
    with pytest.raises(InvalidStatus) as refused:
        connect(url, origin=EVIL, open_timeout=5)
    assert refused.value.response.status_code == 403
    with connect(url, origin=f"http://127.0.0.1:{_port(app.api_url)}", open_timeout=5):
        pass


def test_cross_site_simple_requests_cannot_take_control_or_command(app) -> None:
    for content_type in ("text/plain", "application/x-www-form-urlencoded"):
        status, _ = _request(app.api_url, "POST", "/api/control", b"x",
                             {"Origin": EVIL, "Content-Type": content_type})
        assert status == 403 and app.arbiter.holder is None
    status, body = _request(app.api_url, "POST", "/api/control", b"{}",
                            {"Content-Type": "text/plain"})   # no Origin, still not JSON
    assert status == 415 and app.arbiter.holder is None
    status, body = _request(app.api_url, "POST", "/api/command", b'{"estop": true}',
                            {"Content-Type": "text/plain"})
    assert status == 415 and not app.controller.estop_latch.engaged
    status, _ = _request(app.api_url, "POST", "/api/command", b'{"estop": true}',
                         {"Origin": EVIL, "Content-Type": "application/json"})
    assert status == 403 and not app.controller.estop_latch.engaged


def test_a_busy_viewer_port_is_an_error_naming_the_option() -> None:
    from app.config import AppConfig, ServerConfig, SourceConfig
    from app.ui import TeleopApp

    with socket.socket() as taken:
        taken.bind(("127.0.0.1", 0))
        taken.listen()
        port = taken.getsockname()[1]
        app = TeleopApp(AppConfig(server=ServerConfig(port=port, api_port=free_port(), estop_port=0),
                                  source=SourceConfig(spec="demo")))
        with pytest.raises(ConfigError, match="--port"):
            app.start()
        assert not app.controller.running and not app.pipeline.running
