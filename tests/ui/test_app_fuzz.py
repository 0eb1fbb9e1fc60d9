"""Bad input never gives a 500: crafted tokens and bodies, then a bounded random fuzz of
every endpoint, on a running app (real tornado server)."""

from __future__ import annotations

import http.client
import json
import random
from urllib.parse import urlparse

import pytest
from apphelpers import make_app

ENDPOINTS = ("/api/health", "/api/state", "/api/control", "/api/command", "/api/frame",
             "/api/record", "/ws/frames", "/", "/assets/capture.html", "/assets/../../etc/passwd", "/nope")


@pytest.fixture(scope="module")
def app():
    app = make_app(robot_shapes=True)  # the HTTP API is under test, not the meshes
    yield app
    app.stop()


def _send(app, method: str, path: str, body: bytes | None = None,
          headers: dict[str, bytes | str] | None = None) -> tuple[int, bytes]:
    url = urlparse(app.api_url)
    conn = http.client.HTTPConnection(url.hostname, url.port, timeout=10)
    try:
        conn.putrequest(method, path, skip_accept_encoding=True)
        for name, value in (headers or {}).items():
            conn.putheader(name, value)
        if body is not None:
            conn.putheader("Content-Length", str(len(body)))
        conn.endheaders(body)
        response = conn.getresponse()
        try:
            return response.status, response.read()
        except ConnectionResetError:
            # Tornado refuses a malformed request head (e.g. a control byte in a header
            # value) with a bare 400 and closes at once; the body it never read makes the
            # kernel reset the connection, which can cut the reply after its status line.
            if not 400 <= response.status < 500:
                raise
            return response.status, b""
    finally:
        conn.close()


@pytest.mark.parametrize("token", ["ключ".encode(), b"\xff\xfe", b"a" * 5000, b"tok en",
                                   b"%00"])
@pytest.mark.parametrize("path", ["/api/health", "/api/state", "/api/command"])
def test_a_malformed_token_is_403_never_500(app, token, path) -> None:
    method = "POST" if path == "/api/command" else "GET"
    status, body = _send(app, method, path, b'{"estop": true}',
                         {"Authorization": b"Bearer " + token,
                          "Content-Type": "application/json"})
    assert status == 403 and b"token" in body


@pytest.mark.parametrize("body", [b"\xff\xfe{}", b"\xef\xbb\xbf{\"estop\": true}",
                                  b"[" * 100000 + b"]" * 100000, b"{\"a\":" * 50 + b"1" +
                                  b"}" * 50, b"{\"estop\": tru"])
def test_undecodable_bodies_are_400_with_a_reason(app, body) -> None:
    status, reply = _send(app, "POST", "/api/command", body,
                          {"Content-Type": "application/json"})
    assert status == 400 and json.loads(reply)["error"]


def test_a_bare_estop_works_whatever_else_is_wrong(app) -> None:
    status, _ = _send(app, "POST", "/api/command", b'{"estop": true}',
                      {"Content-Type": "application/json"})
    assert status == 200
    assert app.controller.estop_latch.engaged
    app.controller.reset()


def test_random_requests_to_every_endpoint_give_only_2xx_4xx(app) -> None:
    rng = random.Random(10)
    pieces = [b"{", b"}", b"[", b"]", b'"estop"', b":", b"true", b"null", b",", b"1e999",
              b'"\\ud800"', b"\xff", b"\x00", "é".encode(), b'"mode"', b'"scale"', b"-0"]
    header_values = [b"Bearer ", b"\xff\xfe", "ключ".encode(), b"x" * 300, b"application/json",
                     b"image/jpeg", b"text/plain", b"multipart/form-data; boundary=",
                     b"http://evil.example", b"null", b"127.0.0.1", b"\x7f"]
    statuses = []
    for _ in range(300):
        method = rng.choice(["GET", "POST", "DELETE", "PUT", "PATCH", "OPTIONS", "HEAD"])
        path = rng.choice(ENDPOINTS)
        if rng.random() < 0.5:
            body = b"".join(rng.choice(pieces) for _ in range(rng.randint(0, 30)))
        else:
            body = bytes(rng.randrange(256) for _ in range(rng.randint(0, 200)))
        headers = {}
        for name in rng.sample(["Authorization", "X-Control-Token", "Content-Type", "Origin",
                                "Cookie", "X-Handsfree-Key"], rng.randint(0, 4)):
            headers[name] = b"".join(rng.choice(header_values) for _ in range(rng.randint(1, 3)))
        status, _ = _send(app, method, path, body if method != "GET" else None, headers)
        statuses.append(status)
        assert status < 500, (method, path, body[:80], headers)
    assert _send(app, "GET", "/api/health")[0] == 200
    assert min(statuses) < 300 and max(statuses) >= 400
