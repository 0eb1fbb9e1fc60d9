"""What an in-control viewer, a hostile client or a broken request can still do to a
running app (real viser, real tornado, real websocket clients, loopback only): every API
answer is strict JSON, doubled headers are a 400, a widget takes only what it offers, a
big viewer message closes only that connection."""

from __future__ import annotations

import http.client as httpc
import json
import math
from dataclasses import replace
from pathlib import Path
from urllib.parse import urlparse

import msgspec
import numpy as np
import pytest
from apphelpers import PANEL_APP, RawViewer, http, wait_until, without_robot_meshes
from conftest import free_port
from websockets.exceptions import ConnectionClosed

from app.seam.snapshot import IkReport


@pytest.fixture(scope="module")
def app(tmp_path_factory):
    from app.config import AppConfig, ServerConfig, SourceConfig
    from app.ui import TeleopApp

    dataset = Path(tmp_path_factory.mktemp("hardening")) / "ds"
    cfg = AppConfig(server=ServerConfig(port=free_port(), api_port=free_port(), estop_port=0,
                                        scene_quality=PANEL_APP["scene_quality"]),
                    source=SourceConfig(spec="demo"), dataset=dataset)
    with without_robot_meshes(True):
        app = TeleopApp(cfg)
        app.start()
    yield app
    app.stop()


def _strict(text: bytes) -> object:
    def refuse(name: str):
        raise ValueError(f"{name} is not JSON")

    return json.loads(text, parse_constant=refuse)


def _raw(url: str, method: str, path: str, headers: list[tuple[str, str]],
         body: bytes | None = None) -> tuple[int, bytes]:
    """One request with exactly ``headers`` (repeats kept), no Host of http.client's own."""
    parsed = urlparse(url)
    conn = httpc.HTTPConnection(parsed.hostname, parsed.port, timeout=10)
    try:
        conn.putrequest(method, path, skip_host=True, skip_accept_encoding=True)
        for name, value in headers:
            conn.putheader(name, value)
        if body is not None:
            conn.putheader("Content-Length", str(len(body)))
        conn.endheaders(body)
        response = conn.getresponse()
        return response.status, response.read()
    finally:
        conn.close()


def test_every_api_answer_is_strict_json(app, monkeypatch) -> None:
    api = app.api_url
    real = app.pipeline.snapshot
    monkeypatch.setattr(app.pipeline, "snapshot", lambda: replace(
        real(), ik=IkReport(q=np.full(7, np.nan), error_m=math.nan),
        target_R=np.array([np.inf, 0.0, -np.inf])))
    host = [("Host", urlparse(api).netloc)]
    json_type = [("Content-Type", "application/json")]
    status, body = _raw(api, "POST", "/api/control", host + json_type, b"{}")
    assert status == 200, (status, body)
    token = _strict(body)["token"]
    auth = [("Authorization", f"Bearer {token}")]
    requests = [
        ("GET", "/api/health", [], None), ("GET", "/api/state", [], None),
        ("GET", "/api/record", [], None),
        ("POST", "/api/command", json_type, b'{"estop": true}'),
        ("POST", "/api/command", json_type + auth, b'{"scale": 1e999}'),
        ("POST", "/api/command", json_type + auth, b'{"mode": NaN}'),
        ("POST", "/api/command", json_type, b'{"mode": "continuous"}'),
        ("POST", "/api/command", [("Content-Type", "text/plain")], b"{}"),
        ("POST", "/api/record", json_type + auth, b'{"action": "start", "task": "\\ud83e"}'),
        ("POST", "/api/record", json_type + auth, b'{"action": "stop"}'),
        ("POST", "/api/frame", [("Content-Type", "image/jpeg")], b"\xff\xd8\xff"),
        ("PUT", "/api/state", [], b""), ("GET", "/api/nothing", [], None),
        ("DELETE", "/api/control", auth, None),
    ]
    for method, path, headers, payload in requests:
        status, body = _raw(api, method, path, host + headers, payload)
        assert status < 500, (method, path, status, body)
        answer = _strict(body)  # raises on NaN / Infinity
        assert isinstance(answer, dict), (method, path, body)
    state = _strict(_raw(api, "GET", "/api/state", host)[1])
    assert state["ik"]["error_m"] is None and state["target_R"] == [None, 0.0, None]


def test_a_task_that_is_not_valid_unicode_is_a_400_that_says_why(app) -> None:
    api = app.api_url
    _, grant = http("POST", f"{api}/api/control")
    try:
        status, body = _raw(api, "POST", "/api/record",
                            [("Host", urlparse(api).netloc),
                             ("Content-Type", "application/json"),
                             ("Authorization", f"Bearer {grant['token']}")],
                            b'{"action": "start", "task": "pick \\ud83e"}')
        assert status == 400 and "not valid Unicode" in _strict(body)["error"]
        assert not app.session.episode_recorder.status.recording
    finally:
        http("DELETE", f"{api}/api/control", token=grant["token"])


@pytest.mark.parametrize("name", ["Host", "Origin"])
def test_two_host_or_origin_headers_are_a_400_on_both_ports(app, name) -> None:
    for url in (app.url, app.api_url):
        netloc = urlparse(url).netloc
        if name == "Host":
            headers = [("Host", netloc), ("Host", netloc)]
        else:
            headers = [("Host", netloc), ("Origin", f"http://{netloc}"),
                       ("Origin", f"http://{netloc}")]
        status, body = _raw(url, "GET", "/", headers)
        assert status == 400, (url, status, body)  # ours says why; tornado's parser, too
        assert b"Traceback" not in body
        assert url == app.api_url or b"more than once" in body


def _holder_is(app, viewer: RawViewer) -> bool:
    holder = app.arbiter.holder
    return holder is not None and holder.is_viewer(max(app.server.get_clients()))


def test_a_widget_takes_only_a_value_it_offers_even_from_the_controller(app) -> None:
    viewer = RawViewer(app)
    try:
        viewer.set(viewer.bar.take, True)
        wait_until(lambda: _holder_is(app, viewer), timeout_s=5.0, what="control taken")
        source = app.pipeline.source.name
        controls = viewer.controls
        for handle, value in [(controls.source, "folder:/etc"),
                              (controls.source, "url:http://127.0.0.1:9/x.mjpg"),
                              (controls.scale, 1e9), (controls.scale, math.nan),
                              (controls.frames_to_pick, 2.5), (controls.mode, "warp"),
                              (controls.enable, "yes")]:
            viewer.set(handle, value)
        viewer.ws.send(msgspec.msgpack.encode({  # a field other than the value
            "type": "GuiUpdateMessage", "uuid": controls.source._impl.uuid,
            "updates": {"value": "folder:/etc", "options": ["folder:/etc"]}}))
        viewer.set(controls.mode, "continuous")  # a value it offers goes through
        wait_until(lambda: app.teleop.settings()["mode"] == "continuous", timeout_s=5.0,
                   what="the offered value applied")
        settings = app.teleop.settings()
        assert app.pipeline.source.name == source
        assert "folder:/etc" not in controls.source.options
        assert 0.05 <= settings["scale"] <= 20.0 and math.isfinite(settings["scale"])
        assert settings["frames_to_pick"] == int(settings["frames_to_pick"])
        assert not settings["enabled"]
        assert app.viser_gate.refused >= 8
    finally:
        viewer.close()


def test_a_big_viewer_message_closes_only_that_connection(app) -> None:
    big = RawViewer(app)
    other = RawViewer(app)
    try:
        big.ws.send(b"\x00" * (2 * 1024 * 1024))
        with pytest.raises(ConnectionClosed) as closed:
            for _ in range(200):
                big.ws.recv(timeout=5.0)
        assert closed.value.rcvd is not None and closed.value.rcvd.code == 1009
        other.set(other.bar.estop_button, True)  # the other viewer's E-STOP still answers
        wait_until(lambda: app.teleop.settings()["estop"], timeout_s=5.0, what="e-stop")
    finally:
        other.close()
        big.close()
        token = app.arbiter.take_http()
        if token is not None:
            http("POST", f"{app.api_url}/api/command", {"reset": True}, token=token)
            app.arbiter.release_token(token)
        wait_until(lambda: not {big.client_id, other.client_id} & set(app.server.get_clients()),
                   10.0, "the two viewers gone from the server")


def _listen_queue(port: int) -> int:
    """The kernel's listen-queue length of this process's socket listening on ``port``
    (Linux ``TCP_INFO`` of a listener: ``tcpi_sacked`` is its backlog)."""
    import os
    import socket
    import struct

    with open("/proc/net/tcp") as fh:  # local address, state 0A (listen), inode
        inodes = {f[9] for f in (line.split() for line in list(fh)[1:])
                  if f[3] == "0A" and int(f[1].split(":")[1], 16) == port}
    wanted = {f"socket:[{i}]" for i in inodes}
    fds = []
    for fd in os.listdir("/proc/self/fd"):
        try:
            if os.readlink(f"/proc/self/fd/{fd}") in wanted:
                fds.append(int(fd))
        except OSError:  # closed meanwhile
            continue
    with socket.socket(fileno=os.dup(fds[0])) as sock:
        info = sock.getsockopt(socket.IPPROTO_TCP, socket.TCP_INFO, 104)
    return struct.unpack_from("I", info, 28)[0]


def test_the_viewer_port_queues_a_connection_flood_instead_of_dropping_its_syns(app) -> None:
    from app.security.limits import LISTEN_BACKLOG

    with open("/proc/sys/net/core/somaxconn") as fh:
        expected = min(LISTEN_BACKLOG, int(fh.read()))
    assert expected >= 1024
    assert _listen_queue(app.server.get_port()) == expected
