"""The e-stop port (``app/ui/http/estop_port.py``, ``app/security/estop_server.py``): a
process of its own that latches through the app and answers only then; the app's checks;
half-open connections do not hold it; its death latches the e-stop; stopping ends it.

The bounds on answer times are generous (seconds, for a loaded 2-core machine): the claim
tested is structural (another process answers while this one's event loops are blocked),
the latency under a flood is ``handsfree bench flood``'s."""

from __future__ import annotations

import http.client
import json
import os
import signal
import socket
import threading
import time

import pytest

from app.security import limits
from app.security.hosts import HostAllowlist
from app.security.launch_key import LaunchKey
from app.security.origins import OriginPolicy
from app.security.policy import WebPolicy
from app.ui.http.estop_port import EStopPort


def _post(port: int, path: str = "/api/estop", body: bytes = b"",
          headers: dict[str, str] | None = None, timeout: float = 10.0):
    t0 = time.perf_counter()
    conn = http.client.HTTPConnection("127.0.0.1", port, timeout=timeout)
    conn.request("POST", path, body, headers or {})
    answer = conn.getresponse()
    data = json.loads(answer.read())
    conn.close()
    return answer.status, data, time.perf_counter() - t0


class _Latch:
    """Records who latched; answers settings as the session does."""

    def __init__(self) -> None:
        self.by: list[str] = []

    def __call__(self, by: str) -> dict:
        self.by.append(by)
        return {"estop": True, "enabled": False}


@pytest.fixture
def port_and_latch():
    latch = _Latch()
    port = EStopPort(latch, WebPolicy.for_bind("127.0.0.1", 8080), "127.0.0.1", 0, 8081)
    port.start()
    yield port, latch
    port.stop()


def test_an_estop_is_answered_only_after_the_app_latched_it(port_and_latch) -> None:
    port, latch = port_and_latch
    assert port.pid is not None and port.pid != os.getpid()
    status, body, _ = _post(port.port)
    assert status == 200 and body == {"ok": True, "estop": True, "api_port": 8081,
                                      "settings": {"estop": True, "enabled": False}}
    status, _, _ = _post(port.port, body=b'{"estop": true}',
                         headers={"Content-Type": "application/json"})
    assert status == 200
    assert latch.by == ["an HTTP client (e-stop port)"] * 2


@pytest.mark.parametrize(("path", "body", "headers", "status"), [
    ("/api/command", b"", {}, 404),
    ("/api/estop", b"stop", {"Content-Type": "text/plain"}, 415),
    ("/api/estop", b'{"estop": false}', {"Content-Type": "application/json"}, 400),
    ("/api/estop", b"", {"Host": "evil.example"}, 403),
    ("/api/estop", b"", {"Origin": "http://evil.example"}, 403),
])
def test_refused_requests_latch_nothing(port_and_latch, path, body, headers, status) -> None:
    port, latch = port_and_latch
    got, answer, _ = _post(port.port, path, body, headers)
    assert got == status and answer["error"]
    assert latch.by == []


def test_off_loopback_the_estop_needs_the_launch_key() -> None:
    latch = _Latch()
    key = LaunchKey(8080)
    hosts = HostAllowlist("127.0.0.1")
    port = EStopPort(latch, WebPolicy(hosts, OriginPolicy(hosts), key), "127.0.0.1", 0, 8081)
    port.start()
    try:
        assert _post(port.port)[0] == 403
        assert _post(port.port, headers={"X-Handsfree-Key": key.secret})[0] == 200
        assert latch.by == ["an HTTP client (e-stop port)"]
    finally:
        port.stop()


def test_half_open_connections_are_capped_timed_out_and_do_not_hold_an_estop(
        port_and_latch) -> None:
    port, latch = port_and_latch
    held = []
    for _ in range(300):  # each sends the start of a request and never its end
        s = socket.create_connection(("127.0.0.1", port.port), timeout=5)
        s.sendall(b"POST /api/estop HTTP/1.1\r\nHost: 127.0.0.1\r\n")
        held.append(s)
    status, _, took_s = _post(port.port)
    assert status == 200 and took_s < 3.0
    time.sleep(0.5)
    closed = 0
    for s in held:
        s.setblocking(False)
        try:
            closed += s.recv(1) == b""
        except BlockingIOError:
            pass
        except ConnectionError:
            closed += 1
    assert closed >= 300 - limits.ESTOP_PER_PEER  # the oldest over the per-peer cap
    time.sleep(limits.ESTOP_READ_TIMEOUT_S + 0.5)
    answers = []
    for s in held[-8:]:
        s.settimeout(5)
        with_data = s.recv(4096)
        answers.append(with_data.split(b" ")[1] if with_data else b"closed")
        s.close()
    for s in held[:-8]:
        s.close()
    assert set(answers) <= {b"408", b"closed"} and b"408" in answers
    assert latch.by == ["an HTTP client (e-stop port)"]


def test_a_dead_estop_process_latches_the_estop_and_is_started_again(port_and_latch) -> None:
    port, latch = port_and_latch
    first = port.pid
    assert first is not None
    os.kill(first, signal.SIGKILL)
    deadline = time.monotonic() + 15.0
    while (port.pid in (None, first) or not latch.by) and time.monotonic() < deadline:
        time.sleep(0.05)
    assert latch.by and latch.by[0].startswith("the app: the e-stop port's process ended")
    assert port.restarts == 1 and port.pid not in (None, first)
    assert _post(port.port)[0] == 200


def test_stop_ends_the_estop_process() -> None:
    port = EStopPort(_Latch(), WebPolicy.for_bind("127.0.0.1", 8080), "127.0.0.1", 0, 8081)
    port.start()
    pid = port.pid
    assert pid is not None
    port.stop()
    with pytest.raises(ProcessLookupError):
        os.kill(pid, 0)
    assert port.restarts == 0


def test_the_apps_estop_port_answers_while_both_event_loops_are_blocked(demo_app) -> None:
    """The structural fact: the page's and the API's event loops stuck (as under a flood
    they outrun) hold the API port's e-stop, not the e-stop port's, which latches the app."""
    app = demo_app
    app.teleop.reset()
    api_answer: list[float] = []
    loops = [app.api._loop, app.server._websock_server._background_event_loop]
    for loop in loops:
        loop.call_soon_threadsafe(time.sleep, 4.0)
    try:
        time.sleep(0.2)                       # both loops are now inside the sleep
        api = threading.Thread(target=lambda: api_answer.append(_post(
            app.api.port, "/api/command", b'{"estop": true}',
            {"Content-Type": "application/json"})[2]))
        api.start()
        status, body, took_s = _post(app.estop_port.port)
        assert status == 200 and body["settings"]["estop"] is True
        assert app.teleop.settings()["estop"] is True
        assert took_s < 2.0, f"the e-stop port took {took_s:.2f} s"
        assert body["api_port"] == app.api.port
        api.join(15.0)
        assert api_answer and api_answer[0] > 2.0  # the old path waited for its loop
    finally:
        app.teleop.reset()


def test_the_app_latches_when_its_estop_process_dies(demo_app) -> None:
    app = demo_app
    app.teleop.reset()
    first = app.estop_port.pid
    try:
        os.kill(first, signal.SIGKILL)
        deadline = time.monotonic() + 15.0
        while not app.teleop.settings()["estop"] and time.monotonic() < deadline:
            time.sleep(0.05)
        assert app.teleop.settings()["estop"] is True, "a dead e-stop process left it free"
        while app.estop_port.pid in (None, first) and time.monotonic() < deadline:
            time.sleep(0.05)
        app.teleop.reset()
        assert _post(app.estop_port.port)[0] == 200 and app.teleop.settings()["estop"]
    finally:
        app.teleop.reset()


def test_a_client_that_stops_sending_after_its_request_still_gets_the_answer(
        port_and_latch) -> None:
    port, latch = port_and_latch
    with socket.create_connection(("127.0.0.1", port.port), timeout=10) as s:
        s.sendall(b"POST /api/estop HTTP/1.1\r\nHost: 127.0.0.1\r\nContent-Length: 0\r\n\r\n")
        s.shutdown(socket.SHUT_WR)
        answer = b""
        while chunk := s.recv(4096):
            answer += chunk
    assert answer.startswith(b"HTTP/1.1 200 OK") and b'"estop": true' in answer
    assert latch.by == ["an HTTP client (e-stop port)"]
