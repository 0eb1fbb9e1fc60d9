"""The Python client (``app.client.HandsFree``) against a real served app: demo source,
sim robot, a LeRobot dataset, a 1 s control lease."""

from __future__ import annotations

import json
import subprocess
import sys
import textwrap
import threading
import time
from pathlib import Path

import cv2
import numpy as np
import pytest
from apphelpers import RawViewer, free_port, wait_until
from conftest import free_port_pair

from app.client import (
    BadRequestError,
    ControlHeldError,
    ControlLostError,
    EStopLatchedError,
    FrameRejectedError,
    HandsFree,
    NotInControlError,
    ServerUnreachableError,
    State,
)
from app.errors import ConfigError

REPO = Path(__file__).resolve().parents[2]
LEASE_S = 1.0


@pytest.fixture(scope="module")
def app(tmp_path_factory):
    from app.config import AppConfig, ServerConfig, SourceConfig
    from app.ui import TeleopApp

    api_port = free_port_pair()  # its e-stop port is the next one (the default)
    port = wait_until(lambda: (p := free_port()) not in (api_port, api_port + 1) and p,
                      what="a page port apart from the API's two")
    cfg = AppConfig(server=ServerConfig(port=port, api_port=api_port,
                                        control_lease_s=LEASE_S),
                    source=SourceConfig(spec="demo"),
                    dataset=tmp_path_factory.mktemp("client") / "ds")
    app = TeleopApp(cfg)
    app.start()
    yield app
    app.stop()


def _lost_collector():
    reasons: list[str] = []
    event = threading.Event()

    def on_lost(reason: str) -> None:
        reasons.append(reason)
        event.set()

    return reasons, event, on_lost


@pytest.mark.slow
def test_the_client_keeps_control_past_the_lease_and_gives_it_back(app) -> None:
    reasons, _, on_lost = _lost_collector()
    with HandsFree(app.api_url, on_lost=on_lost) as hf:
        assert hf.in_control and app.arbiter.holder.kind == "http"
        time.sleep(3 * LEASE_S)    # time passing: only the background renewal speaks
        assert hf.in_control and hf.state().control_held
        settings = hf.enable()
        assert settings.enabled and not settings.estop
        state = wait_until(lambda: (s := hf.state()).robot.enabled and s, what="enabled")
        assert isinstance(state, State) and state.control_by == "an HTTP client"
        assert len(state.robot.q) == len(state.robot.joint_names) == 7
    assert reasons == [] and not hf.in_control
    state = hf.state()                             # anyone may still look
    assert not state.control_held and not state.robot.enabled


@pytest.mark.slow
def test_a_script_that_stops_renewing_learns_why_it_lost_control(app) -> None:
    reasons, _, on_lost = _lost_collector()
    hf = HandsFree(app.api_url, on_lost=on_lost)
    hf.take_control()
    hf._lease.stop()                               # the script hangs; the lease runs out
    wait_until(lambda: app.arbiter.holder is None, 3 * LEASE_S, "the lease run out")
    with pytest.raises(ControlLostError, match=f"sent nothing for {LEASE_S:.1f} s") as lost:
        hf.enable()
    assert lost.value.status == 403 and "take control again" in str(lost.value)
    assert reasons == [lost.value.reason] and not hf.in_control
    with pytest.raises(ControlLostError):         # refused at once, nothing sent
        hf.reset()
    assert not app.teleop.settings()["enabled"]
    hf.take_control()                              # free again: take it back
    assert hf.in_control and hf.lost_reason is None
    hf.close()


@pytest.mark.slow
def test_control_taken_away_is_noticed_in_the_background_and_every_page_is_told(app) -> None:
    reasons, lost, on_lost = _lost_collector()
    viewer = RawViewer(app)
    try:
        with HandsFree(app.api_url, on_lost=on_lost) as hf:
            viewer.received_until_marker(app)      # the page's first build
            app.arbiter.release_token(hf._lease.token)
            assert lost.wait(2 * LEASE_S), "the client did not notice the loss"
            assert "released control" in reasons[0] and not hf.in_control
            with pytest.raises(ControlLostError, match="released control"):
                hf.enable()

            def toasts(messages: list[dict]) -> list[dict]:
                return [m for m in messages if m.get("type") == "NotificationShowMessage"
                        and m.get("props", {}).get("title") == "Control released"]
            found = toasts(viewer.received_until(toasts, 5.0, "the page's toast"))
            assert "robot holds" in found[0]["props"]["body"]
    finally:
        viewer.close()


@pytest.mark.slow
def test_errors_name_their_cause(app) -> None:
    with HandsFree(app.api_url) as hf:
        other = HandsFree(app.api_url)
        with pytest.raises(ControlHeldError, match="held by an HTTP client") as held:
            other.take_control()
        assert held.value.status == 409
        with pytest.raises(NotInControlError, match="take_control"):
            other.enable()
        with pytest.raises(BadRequestError, match="mode.*valid choices") as bad:
            hf.command(mode="teleport")
        assert bad.value.status == 400
        # anyone may stop the robot; Enable is refused while it is latched
        assert other.estop().estop
        with pytest.raises(EStopLatchedError, match="reset it first") as latched:
            hf.enable()
        assert latched.value.status == 409
        assert not hf.reset().estop and hf.enable().enabled
        with pytest.raises(FrameRejectedError, match="--source browser") as frame:
            hf.push_frame(cv2.imencode(".jpg", np.zeros((48, 64, 3), np.uint8))[1].tobytes())
        assert frame.value.status == 409
    with pytest.raises(ServerUnreachableError, match="handsfree serve"):
        HandsFree(f"http://127.0.0.1:{free_port()}", timeout_s=2).state()


@pytest.mark.slow
def test_states_stream_new_snapshots_at_the_rate_asked(app) -> None:
    hf = HandsFree(app.api_url, take_control=False)
    start = time.monotonic()
    states = list(hf.states(rate_hz=10, count=5))
    assert time.monotonic() - start >= 0.35
    seqs = [s.seq for s in states]
    assert seqs == sorted(set(seqs)) and len(seqs) == 5


@pytest.mark.slow
def test_record_saves_the_block_and_discards_it_when_the_block_fails(app) -> None:
    with HandsFree(app.api_url) as hf:
        before = hf.record_status()
        with hf.record("follow the demo hand") as started:
            assert started.recording and started.task == "follow the demo hand"
            wait_until(lambda: hf.record_status().frames >= 5, what="frames recorded")
        with pytest.raises(RuntimeError, match="the script failed"):
            with hf.record("a failed take"):
                wait_until(lambda: hf.record_status().frames >= 2, what="frames recorded")
                raise RuntimeError("the script failed")
        status = hf.record_status()
    assert not status.recording
    assert status.saved == before.saved + 1 and status.discarded == before.discarded + 1
    assert app.episode_recorder.drain(30)
    info = json.loads((app.config.dataset / "meta" / "info.json").read_text())
    assert info["total_episodes"] == before.saved + 1


@pytest.mark.slow
def test_pushed_frames_reach_a_browser_source(app) -> None:
    app.switch_source("browser")
    try:
        hf = HandsFree(app.api_url, take_control=False)
        jpeg = cv2.imencode(".jpg", np.full((480, 640, 3), 128, np.uint8))[1].tobytes()
        result = hf.push_frame(jpeg)
        assert result.accepted and result.frames >= 1
        with pytest.raises(FrameRejectedError, match="not a decodable") as bad:
            hf.push_frame(b"\xff\xd8garbage")
        assert bad.value.status == 422
        with pytest.raises(TypeError, match="JPEG file's bytes"):
            hf.push_frame("frame.jpg")  # type: ignore[arg-type]
    finally:
        app.switch_source("demo")


def _run(*args: str, timeout: float = 60) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "app.cli", *args], cwd=REPO, text=True,
                          capture_output=True, timeout=timeout)


@pytest.mark.slow
def test_the_command_line_client(app) -> None:
    url = ["client", "--url", app.api_url]
    done = _run(*url, "state")
    assert done.returncode == 0, done.stderr
    assert json.loads(done.stdout)["control"]["held"] is False
    done = _run(*url, "state", "--watch", "10", "--count", "2")
    assert done.returncode == 0 and len(done.stdout.splitlines()) == 2, done.stderr
    assert "end-to-end" in done.stdout
    done = _run(*url, "estop")
    assert done.returncode == 0 and "e-stop latched: True" in done.stdout, done.stderr
    done = _run(*url, "enable")
    assert done.returncode == 1 and "reset it first" in done.stderr
    done = _run(*url, "reset")
    assert done.returncode == 0 and "e-stop latched: False" in done.stdout, done.stderr
    saved = app.episode_recorder.status.saved
    done = _run(*url, "record", "wave at the camera", "--seconds", "0.5")
    assert done.returncode == 0 and "saved" in done.stdout, done.stderr
    assert app.episode_recorder.status.saved == saved + 1
    done = _run("client", "--url", f"http://127.0.0.1:{free_port()}", "state")
    assert done.returncode == 1 and "is 'handsfree serve' running" in done.stderr


@pytest.mark.slow
def test_the_readme_example_runs(app) -> None:
    readme = (REPO / "README.md").read_text()
    marker = "<!-- client-example -->"
    assert marker in readme, "README.md lost its client example"
    block = textwrap.dedent(readme.split(marker, 1)[1].split("```python", 1)[1]
                            .split("```", 1)[0])
    assert len(block.strip().splitlines()) <= 12
    script = block.replace("http://127.0.0.1:8081", app.api_url)
    assert script != block, "the example no longer talks to http://127.0.0.1:8081"
    saved = app.episode_recorder.status.saved
    done = subprocess.run([sys.executable, "-c", script], cwd=REPO, text=True,
                          capture_output=True, timeout=120)
    assert done.returncode == 0, done.stderr
    assert "end-to-end" in done.stdout and "ms" in done.stdout
    assert app.episode_recorder.status.saved == saved + 1


def test_each_refusal_is_the_error_of_its_cause() -> None:
    from app.client import ConflictError, ForbiddenError, RecordingError
    from app.client.transport import raise_for

    raise_for(200, {}, "anything")                  # success raises nothing
    cases = [(400, None, BadRequestError), (403, None, ForbiddenError),
             (403, {403: NotInControlError}, NotInControlError), (409, None, ConflictError),
             (409, {409: RecordingError}, RecordingError), (413, None, FrameRejectedError)]
    for status, by_status, expected in cases:
        with pytest.raises(expected, match=f"start recording: the reason \\(HTTP {status}\\)"):
            raise_for(status, {"error": "the reason"}, "start recording", by_status)
    with pytest.raises(ControlLostError, match="control lost: silent for 5.0 s") as lost:
        raise_for(403, {"error": "x", "control_lost": "silent for 5.0 s"}, "enable",
                  {403: NotInControlError})
    assert lost.value.reason == "silent for 5.0 s" and isinstance(lost.value, NotInControlError)


def test_a_bad_server_url_is_refused_before_any_request() -> None:
    for url in ("127.0.0.1:8081", "ftp://127.0.0.1:8081", "http://"):
        with pytest.raises(ConfigError, match="http\\(s\\)://HOST:PORT"):
            HandsFree(url)
    with pytest.raises(ConfigError, match="timeout_s"):
        HandsFree("http://127.0.0.1:8081", timeout_s=0)


def test_estop_goes_to_the_estop_port_first_and_else_to_the_api(app) -> None:
    """``estop()`` uses the flood-proof e-stop port (the API's port + 1 by default); with
    that port unreachable it still latches through the API."""
    from app.client.handsfree import next_port_url

    assert app.estop_url == next_port_url(app.api_url)
    before = app.estop_port.latches
    try:
        assert HandsFree(app.api_url, take_control=False).estop().estop
        assert app.estop_port.latches == before + 1 and app.teleop.settings()["estop"]
        app.teleop.reset()
        elsewhere = f"http://127.0.0.1:{free_port()}"
        assert HandsFree(app.api_url, take_control=False, estop_url=elsewhere).estop().estop
        assert app.estop_port.latches == before + 1 and app.teleop.settings()["estop"]
    finally:
        app.teleop.reset()


def test_a_guessed_estop_port_of_another_app_is_not_trusted() -> None:
    """At the API's port + 1 answers a server that names another API port: its "latched"
    is not ours, so the client goes on to its own API (here: unreachable, and says so)."""
    import http.server

    class Stranger(http.server.BaseHTTPRequestHandler):
        def do_POST(self) -> None:  # noqa: N802 - the http.server hook
            body = json.dumps({"ok": True, "estop": True, "api_port": 1,
                               "settings": {"mode": "discrete", "frames_to_pick": 7,
                                            "scale": 2.0, "enabled": False,
                                            "estop": True}}).encode()
            self.send_response(200)
            self.send_header("Content-Length", str(len(body)))
            self.end_headers()
            self.wfile.write(body)

        def log_message(self, *args) -> None:
            pass

    server = http.server.HTTPServer(("127.0.0.1", 0), Stranger)
    threading.Thread(target=server.serve_forever, daemon=True).start()
    try:
        api = f"http://127.0.0.1:{server.server_address[1] - 1}"
        with pytest.raises(ServerUnreachableError):
            HandsFree(api, take_control=False, timeout_s=2).estop()
    finally:
        server.shutdown()
        server.server_close()
