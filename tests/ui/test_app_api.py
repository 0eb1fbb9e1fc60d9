"""The HTTP API, the single-controller token and the worker's failure handling, on one
running app (real viser, tornado, Commander, HandMapper, PlaCo controller; demo source)."""

from __future__ import annotations

import time
from functools import partial

import numpy as np
import pytest
from apphelpers import http, make_app, wait_until

from app.client import HandsFree
from app.geometry.mapper import HandMapper
from app.ui.serve import build_parser, config_from_args


class FailOnce:
    """The real gesture stage, made to raise once on its ``fail_at``-th frame."""

    def __init__(self, inner, fail_at: int) -> None:
        self.inner, self.calls, self.fail_at = inner, 0, fail_at

    def update(self, hands, timestamp_s):
        self.calls += 1
        if self.calls == self.fail_at:
            raise RuntimeError("injected gesture failure")
        return self.inner.update(hands, timestamp_s)

    def reset(self) -> None:
        self.inner.reset()

    def __getattr__(self, name):
        return getattr(self.inner, name)


@pytest.fixture(scope="module")
def app():
    app = make_app(control_lease_s=1.0, robot_shapes=True)  # the API, not the meshes
    yield app
    app.stop()


_wait = partial(wait_until, timeout_s=10.0)


def test_binds_to_localhost_unless_asked() -> None:
    args = build_parser().parse_args([])
    assert config_from_args(args).server.host == "127.0.0.1"
    assert config_from_args(build_parser().parse_args(["--host", "0.0.0.0"])).server.host == \
        "0.0.0.0"


def test_server_sockets_are_on_loopback(app) -> None:
    assert app.server.get_host() == "127.0.0.1"
    assert app.url.startswith("http://127.0.0.1:") and app.api_url.startswith("http://127.0.0.1:")


@pytest.mark.slow
def test_the_robot_moves_only_while_someone_holds_control_with_enable_on(app) -> None:
    first = http("GET", app.api_url + "/api/state")[1]
    time.sleep(1.5)                    # time passing: the demo operator points meanwhile
    later = http("GET", app.api_url + "/api/state")[1]
    assert not later["control"]["held"] and not later["robot"]["enabled"]
    np.testing.assert_allclose(first["robot"]["q"], later["robot"]["q"], atol=1e-9)


@pytest.mark.slow
def test_health_and_state_show_the_demo_loop_moving_the_robot(app) -> None:
    status, health = http("GET", app.api_url + "/api/health")
    assert status == 200 and health["worker_running"] and health["demo"]
    token = http("POST", app.api_url + "/api/control")[1]["token"]
    assert http("POST", app.api_url + "/api/command", {"enable": True}, token=token)[0] == 200
    first = http("GET", app.api_url + "/api/state", token=token)[1]
    state = _wait(lambda: (s := http("GET", app.api_url + "/api/state",
                                     token=token)[1])["target_R"] and s)
    assert state["hands"] and len(state["hands"][0]["keypoints_px"]) == 21
    assert state["gesture"] in ("open", "index")
    assert set(state["latencies_ms"]) >= {"capture", "perception", "gestures", "mapping", "handover"}
    assert len(state["robot"]["q"]) == 7 and state["hand_R"] is not None
    # the arm follows the demo's targets: joints change
    _wait(lambda: not np.allclose(first["robot"]["q"], http(
        "GET", app.api_url + "/api/state", token=token)[1]["robot"]["q"]))
    http("DELETE", app.api_url + "/api/control", token=token)


def test_second_client_cannot_command_without_the_token(app) -> None:
    api = app.api_url
    status, body = http("POST", api + "/api/control")
    assert status == 200
    token = body["token"]
    try:
        assert http("POST", api + "/api/control")[0] == 409  # someone else: view only
        assert http("POST", api + "/api/command", {"mode": "continuous"})[0] == 403
        assert http("POST", api + "/api/command", {"mode": "continuous"}, token="forged")[0] == 403
        assert http("GET", api + "/api/state")[1]["mode"] == "discrete"
        status, body = http("POST", api + "/api/command", {"mode": "continuous"}, token=token)
        assert status == 200 and body["settings"]["mode"] == "continuous"
        assert http("POST", api + "/api/command", {"mode": "teleport"}, token=token)[0] == 400
        assert http("POST", api + "/api/command", {"fly": True}, token=token)[0] == 400
        http("POST", api + "/api/command", {"mode": "discrete"}, token=token)
        # anyone may stop the robot; only the controller may reset
        assert http("POST", api + "/api/command", {"estop": True})[0] == 200
        assert _wait(lambda: http("GET", api + "/api/state")[1]["robot"]["estop"])
        assert http("POST", api + "/api/command", {"reset": True})[0] == 403
        assert http("POST", api + "/api/command", {"reset": True}, token=token)[0] == 200
        assert _wait(lambda: not http("GET", api + "/api/state")[1]["robot"]["estop"])
    finally:
        http("DELETE", api + "/api/control", token=token)


@pytest.mark.slow
def test_control_lapses_when_its_client_goes_away(app) -> None:
    api = app.api_url
    token = http("POST", api + "/api/control")[1]["token"]
    assert http("GET", api + "/api/state")[1]["control"]["held"]
    _wait(lambda: app.arbiter.holder is None, what="the 1.0 s lease lapsed")  # it vanished
    assert http("POST", api + "/api/command", {"home": True}, token=token)[0] == 403
    state = http("GET", api + "/api/state")[1]
    assert not state["control"]["held"]
    # the deadman dropped with the controller: the robot holds until someone enables it
    assert not state["robot"]["enabled"] and not state["settings"]["enabled"]
    assert _wait(lambda: http("GET", api + "/api/state")[1]["robot"]["holding"])
    # free again: a client renewing its lease in the background keeps control (and the
    # deadman) past the lease, and learns why when it lost it
    status, body = http("POST", api + "/api/command", {"home": True}, token=token)
    assert status == 403 and "sent nothing for 1.0 s" in body["control_lost"]
    with HandsFree(api) as hf:
        assert hf.enable().enabled
        assert _wait(lambda: not hf.state().robot.holding)
        time.sleep(1.5)  # time passing: past the 1.0 s lease
        state = hf.state()
        assert state.control_held and state.robot.enabled and hf.in_control


def test_frames_are_refused_when_the_source_is_not_the_browser(app) -> None:
    status, body = http("POST", app.api_url + "/api/frame", raw=b"\xff\xd8\xff")
    assert status == 409 and "--source browser" in body["error"]


def test_switching_profile_takes_effect_without_restart(app) -> None:
    from app.geometry.robot_fit import RobotFit

    old = app.mapper.profile
    T = np.array(old.robot.T_robot_workspace, dtype=float)
    T[2, 3] += 0.05  # W raised by 5 cm in R
    new = old.replace(robot=RobotFit.from_transform(T))
    seq = app.pipeline.snapshot().seq
    app.switch_profile(new)
    try:
        snap = _wait(lambda: (s := app.pipeline.snapshot()).seq > seq + 2 and s.hands and s)
        expected = HandMapper(new).pixel_to_robot(snap.hands[0].keypoints_px)
        np.testing.assert_allclose(snap.hand_R, expected, atol=1e-9)
        # the safety stage clips to the new W too
        np.testing.assert_allclose(app.controller.workspace.center_R[2] -
                                   0.05, HandMapper(old).workspace_to_robot(
                                       np.array([[0.225, 0.35]]))[0][2], atol=1e-9)
    finally:
        app.switch_profile(old)


@pytest.mark.slow
def test_wizard_moves_the_apps_arm_and_pauses_teleoperation(app) -> None:
    target = app.controller.workspace.center_R + 0.03 * app.controller.workspace.normal_R
    reached = app.wizard_tool.move_tool_to(target)
    assert np.linalg.norm(reached - target) < 2e-3
    assert not app.teleop.settings()["enabled"]  # the demo hand no longer drives the arm
    time.sleep(0.5)  # time passing: the arm stays where the wizard put it
    np.testing.assert_allclose(app.controller.state.tool_position, reached, atol=1e-3)


@pytest.mark.slow
def test_worker_exception_is_shown_robot_holds_and_worker_restarts(app) -> None:
    pipeline = app.pipeline
    app.teleop.set_enabled(True)
    _wait(lambda: not pipeline.snapshot().robot.holding)  # following the demo's target
    pipeline._gestures = FailOnce(pipeline._gestures, fail_at=5)
    snap = _wait(lambda: (s := pipeline.snapshot()).errors and s)
    assert "injected gesture failure" in snap.errors[0] and "restarting" in snap.errors[0]
    # the robot holds while the worker is down (the next control tick brakes it)
    _wait(lambda: (s := pipeline.snapshot()).errors and s.robot.holding, timeout_s=0.4)
    assert "injected gesture failure" in app.page.camera.errors.content or _wait(
        lambda: "injected" in app.page.camera.errors.content)
    after = _wait(lambda: (s := pipeline.snapshot()).worker_restarts == 1 and not s.errors
                  and s.seq > snap.seq + 5 and s)
    assert after.frame is not None and pipeline.running


@pytest.mark.slow
def test_stalled_source_holds_the_robot_and_bad_uploads_are_counted() -> None:
    import cv2

    from app.config import SourceConfig
    from app.sources import PushSource

    app = make_app(source=PushSource(SourceConfig(max_width=800, max_height=600)),
                   robot_shapes=True)
    try:
        api = app.api_url
        state = _wait(lambda: (s := http("GET", api + "/api/state")[1])["errors"] and s)
        assert "no frames from browser" in state["errors"][0]
        assert state["robot"]["holding"] and state["source"]["status"] == "waiting"
        status, body = http("POST", api + "/api/frame", raw=b"\xff\xd8garbage")
        assert status == 422 and "not a decodable" in body["error"]
        huge = cv2.imencode(".jpg", np.zeros((700, 1000, 3), np.uint8))[1].tobytes()
        status, body = http("POST", api + "/api/frame", raw=huge)
        assert status == 413 and "more than the 800x600" in body["error"]
        assert http("GET", api + "/api/state")[1]["source"]["dropped"] == 2
    finally:
        app.stop()


@pytest.mark.slow
def test_switching_to_the_browser_source_takes_pushed_frames(app, model_paths) -> None:
    import cv2

    app.switch_source("browser")
    try:
        blank = cv2.imencode(".jpg", np.full((480, 640, 3), 128, np.uint8))[1].tobytes()

        def push_and_look():
            status, body = http("POST", app.api_url + "/api/frame", raw=blank)
            assert status == 200 and body["accepted"]
            state = http("GET", app.api_url + "/api/state")[1]
            return state["source"]["name"] == "browser" and state["frame_index"] is not None \
                and state["seq"] > 0 and state["hands"] == [] and state
        # the new source numbers its frames from 0 again; the worker still takes them
        state = _wait(push_and_look, timeout_s=60)
        assert not state["source"]["demo"] and state["frame_index"] < state["source"]["frames"]
    finally:
        app.switch_source("demo")


def test_other_sites_cannot_push_frames_from_the_users_browser(app) -> None:
    import urllib.request

    import websockets.exceptions
    import websockets.sync.client

    app.switch_source("browser")
    try:
        frames = app.pipeline.source.stats.frames
        req = urllib.request.Request(app.api_url + "/api/frame", data=b"\xff\xd8\xff",
                                     method="POST", headers={"Content-Type": "text/plain"})
        try:
            urllib.request.urlopen(req, timeout=10)
        except urllib.error.HTTPError as exc:
            assert exc.code == 415 and b"image/jpeg" in exc.read()
        else:
            raise AssertionError("a frame sent as text/plain (a cross-site simple request) "
                                 "was accepted")
        ws_url = app.api_url.replace("http://", "ws://") + "/ws/frames"
        with pytest.raises(websockets.exceptions.InvalidStatus) as refused:
            websockets.sync.client.connect(ws_url, origin="http://attacker.example",
                                           open_timeout=10)
        assert refused.value.response.status_code == 403
        with websockets.sync.client.connect(ws_url, origin=app.api_url, open_timeout=10) as ws:
            ws.send(b"\xff\xd8garbage")
            assert '"accepted": false' in ws.recv(timeout=10)
        assert app.pipeline.source.stats.frames == frames
    finally:
        app.switch_source("demo")


@pytest.mark.slow
def test_ros_bridge_starts_disabled_and_holds_without_a_robot() -> None:
    from app.config import AppConfig, ServerConfig, SourceConfig
    from app.errors import ConfigError
    from app.robot.bridges.ros import RosBridgeConfig
    from app.ui import TeleopApp

    rosbridge_config = RosBridgeConfig.from_url

    assert (rosbridge_config("ws://10.0.0.7:9191").host,
            rosbridge_config("ws://10.0.0.7:9191").port) == ("10.0.0.7", 9191)
    with pytest.raises(ConfigError, match="ws://HOST:PORT"):
        rosbridge_config("http://robot")
    from conftest import free_port

    app = TeleopApp(AppConfig(server=ServerConfig(port=free_port(), api_port=free_port(), estop_port=0),
                              source=SourceConfig(spec="demo"), bridge="ros",
                              rosbridge_url=f"ws://127.0.0.1:{free_port()}"))
    app.start()
    try:
        # a real arm never moves before someone holds the deadman
        state = _wait(lambda: (s := http("GET", app.api_url + "/api/state")[1])["robot"][
            "holding"] and "deadman" in s["robot"]["reason"] and s, what="holding: deadman")
        assert not state["robot"]["enabled"]
    finally:
        app.stop()
