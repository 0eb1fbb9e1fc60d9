"""E-stop means stop, on a running app (demo operator, real Commander and controller)."""

from __future__ import annotations

import time

import numpy as np
import pytest
from apphelpers import http, make_app, wait_until


@pytest.fixture(scope="module")
def app():
    app = make_app(robot_shapes=True)  # the e-stop is under test, not the meshes
    yield app
    app.stop()


def _state(app, token):
    return http("GET", app.api_url + "/api/state", token=token)[1]


def _q_span_over(app, token, seconds: float, enough: float = np.inf) -> float:
    """Largest joint change [rad] seen while polling for ``seconds`` (or until it passes
    ``enough``)."""
    first = np.asarray(_state(app, token)["robot"]["q"])
    span = 0.0
    deadline = time.monotonic() + seconds
    while time.monotonic() < deadline and span <= enough:
        time.sleep(0.1)  # time passing: a sample every 0.1 s of the watched stretch
        span = max(span, float(np.abs(np.asarray(_state(app, token)["robot"]["q"]) - first).max()))
    return span


@pytest.mark.slow
def test_after_estop_and_reset_the_robot_holds_until_enabled_and_rearmed(app) -> None:
    api = app.api_url + "/api/command"
    token = http("POST", app.api_url + "/api/control")[1]["token"]
    try:
        assert http("POST", api, {"enable": True}, token=token)[0] == 200
        assert _q_span_over(app, token, 10.0, enough=1e-3) > 1e-3  # the demo operator drives it
        status, body = http("POST", api, {"estop": True})      # anyone may stop it
        assert status == 200 and body["settings"]["estop"] and not body["settings"]["enabled"]
        time.sleep(1.5)                         # time passing: the gestures go on meanwhile
        status, body = http("POST", api, {"enable": True}, token=token)
        assert status == 409 and "reset" in body["error"]      # Enable refused while latched
        assert http("POST", api, {"reset": True}, token=token)[0] == 200
        wait_until(lambda: not _state(app, token)["robot"]["estop"], 5.0, "the reset")
        state = _state(app, token)
        assert not state["robot"]["estop"] and not state["settings"]["enabled"]
        assert _q_span_over(app, token, 1.5) < 1e-6            # no drive to an old pick
        assert http("POST", api, {"enable": True}, token=token)[0] == 200
        # A fresh OPEN, then INDEX held N frames: it moves (the demo's cycle is ~4 s; a
        # loaded machine processes fewer frames, so allow a few cycles).
        assert _q_span_over(app, token, 20.0, enough=1e-3) > 1e-3
    finally:
        http("DELETE", app.api_url + "/api/control", token=token)


def test_estop_and_reset_in_one_body_stays_latched(app) -> None:
    api = app.api_url + "/api/command"
    token = http("POST", app.api_url + "/api/control")[1]["token"]
    try:
        status, body = http("POST", api, {"estop": True, "reset": True, "enable": True},
                            token=token)
        assert status == 200 and body["settings"]["estop"] and not body["settings"]["enabled"]
        time.sleep(0.2)  # time passing: it stays latched
        assert _state(app, token)["robot"]["estop"]
    finally:
        http("POST", api, {"reset": True}, token=token)
        http("DELETE", app.api_url + "/api/control", token=token)
