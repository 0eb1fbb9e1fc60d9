"""The rosbridge link against a local rosbridge v2 server (tests/robot/conftest.py)."""

from __future__ import annotations

import time

import numpy as np
import pytest
from conftest import wait_until

from app.errors import ConfigError
from app.robot import RobotController
from app.robot.bridges import RosBridge, RosBridgeConfig

from .conftest import PacedReference

COMMAND_TOPIC = "/robot/limb/right/joint_command"


def _wait(predicate, timeout_s=5.0) -> bool:
    """True once ``predicate()`` holds (polled every 10 ms); False after ``timeout_s`` [s]."""
    try:
        wait_until(predicate, timeout_s, poll_s=0.01)
    except AssertionError:
        return False
    return True


def _stream(controller, target, seconds):
    """Send ``target`` at 30 Hz for ``seconds``; returns the wall time of the last one."""
    t0 = time.monotonic()
    last_wall = time.time()
    while time.monotonic() - t0 < seconds:
        controller.set_target(target)
        last_wall = time.time()
        time.sleep(1 / 30)  # time passing: a producer at the camera's 30 Hz
    return last_wall


def _stamp(received):
    stamp = received.message["msg"]["header"]["stamp"]
    return stamp["secs"] + stamp["nsecs"] * 1e-9


@pytest.fixture()
def sawyer_link(rosbridge, model, workspace, sawyer):
    bridge = RosBridge(sawyer.joint_names, RosBridgeConfig(port=rosbridge.port))
    controller = RobotController(model, workspace, bridge)
    controller.start()
    assert bridge.wait_connected(5.0), "bridge never connected to the fake rosbridge"
    yield rosbridge, bridge, controller
    controller.stop()


@pytest.mark.slow
def test_sawyer_joint_commands_content_and_rate(sawyer_link, sawyer, workspace):
    server, bridge, controller = sawyer_link
    assert _wait(lambda: server.ops("advertise", COMMAND_TOPIC), 2.0)
    assert server.ops("advertise", COMMAND_TOPIC)[0].message["type"] \
        == "intera_core_msgs/JointCommand"
    assert _wait(lambda: server.ops("subscribe", "/robot/joint_states"), 2.0)
    assert _wait(lambda: bridge.measured_q() is not None)
    measured = bridge.measured_q()
    assert np.allclose(measured, server.joint_positions)          # read by joint name
    assert not server.ops("publish", COMMAND_TOPIC)                # nothing before a target
    with PacedReference() as reference:
        _stream(controller, workspace.center_R, 1.2)
    sent = server.ops("publish", COMMAND_TOPIC)
    first = sent[0].message["msg"]
    assert first["mode"] == 1 and first["names"] == list(sawyer.joint_names)
    assert len(first["position"]) == 7 and all(np.isfinite(first["position"]))
    # Commands start where the real arm is (its joint_states), not at some other pose.
    assert np.abs(np.array(first["position"]) - measured).max() < 0.05
    times = np.array([r.t_s for r in sent])
    window = times[(times > times[0] + 0.2) & (times < times[-1] - 0.1)]
    rate = (len(window) - 1) / (window[-1] - window[0])
    # ~100 Hz: as close as an idle loop paced the same way gets on this machine now.
    assert 0.85 * min(100.0, reference.rate_hz) <= rate <= 115, (rate, reference.rate_hz)
    seqs = [r.message["msg"]["header"]["seq"] for r in sent]
    assert seqs == sorted(seqs)


@pytest.mark.slow
def test_watchdog_silences_the_link_within_300_ms(sawyer_link, workspace):
    server, bridge, controller = sawyer_link
    t_last = _stream(controller, workspace.center_R, 0.5)
    time.sleep(0.6)  # time passing: the 0.3 s watchdog fires and what it let through lands
    sent = server.ops("publish", COMMAND_TOPIC)
    # The last command left the bridge (its header stamp) within 0.3 s of the last target…
    assert sent and 0.1 < _stamp(sent[-1]) - t_last <= 0.3
    assert controller.state.watchdog_stale and not controller.state.bridge.publishing
    # …and the link stays silent.
    time.sleep(0.3)  # time passing: nothing more is sent meanwhile
    assert len(server.ops("publish", COMMAND_TOPIC)) == len(sent)


@pytest.mark.slow
def test_reconnects_after_the_server_restarts(sawyer_link, workspace):
    server, bridge, controller = sawyer_link
    _stream(controller, workspace.center_R, 0.3)
    server.stop()
    assert _wait(lambda: not bridge.status().connected, 3.0)
    assert _wait(lambda: not controller.state.bridge.connected, 0.1)   # the UI sees it
    _stream(controller, workspace.center_R, 0.3)                  # commands while down: dropped
    server.clear()
    server.start()
    assert _wait(lambda: bridge.connections == 2, 10.0), "no reconnection"
    assert _wait(lambda: server.ops("advertise", COMMAND_TOPIC), 2.0)   # re-advertised
    time.sleep(0.3)  # time passing: no replay of old commands meanwhile
    assert not server.ops("publish", COMMAND_TOPIC)
    assert _wait(lambda: server.ops("subscribe", "/robot/joint_states"), 2.0)
    assert _wait(lambda: bridge.measured_q() is not None, 2.0)
    _stream(controller, workspace.center_R, 0.5)
    sent = server.ops("publish", COMMAND_TOPIC)
    assert len(sent) > 30
    # Motion restarts from the arm's reported joints, not from where the app left off.
    assert np.abs(np.array(sent[0].message["msg"]["position"])
                  - server.joint_positions).max() < 0.05
    assert controller.state.error is not None and "link down" in controller.state.error


def test_no_joint_states_means_no_commands(rosbridge, model, workspace, sawyer):
    rosbridge.stream_joint_states = False
    bridge = RosBridge(sawyer.joint_names, RosBridgeConfig(port=rosbridge.port))
    with RobotController(model, workspace, bridge) as controller:
        assert bridge.wait_connected(5.0)
        _stream(controller, workspace.center_R, 0.5)
        state = controller.state
    assert not rosbridge.ops("publish", COMMAND_TOPIC)
    assert "no joint states" in state.error and state.at_rest


@pytest.mark.slow
def test_joint_states_going_quiet_on_a_live_link_stops_the_commands(sawyer_link, workspace):
    rosbridge, bridge, controller = sawyer_link
    _stream(controller, workspace.center_R, 0.5)
    assert rosbridge.ops("publish", COMMAND_TOPIC), "no commands while joint states were fresh"
    rosbridge.stream_joint_states = False
    _stream(controller, workspace.center_R, 1.0)   # targets keep coming, the link stays up
    quiet_since = time.monotonic() - 0.3
    late = [r for r in rosbridge.ops("publish", COMMAND_TOPIC) if r.t_s > quiet_since]
    state = controller.state
    assert not late, f"{len(late)} commands sent with joint states older than the timeout"
    assert bridge.status().connected and not state.bridge.publishing
    assert "joint states" in state.error


def test_generic_mode_publishes_joint_trajectories(rosbridge, sawyer):
    config = RosBridgeConfig(port=rosbridge.port, mode="trajectory",
                             command_topic="/arm/command")
    bridge = RosBridge(sawyer.joint_names, config)
    bridge.open()
    try:
        assert bridge.wait_connected(5.0)
        q = np.linspace(-0.3, 0.3, 7)
        bridge.send(q, np.full(7, 0.1))
        assert _wait(lambda: rosbridge.ops("publish", "/arm/command"), 2.0)
        advert = rosbridge.ops("advertise", "/arm/command")[0].message
        assert advert["type"] == "trajectory_msgs/JointTrajectory"
        msg = rosbridge.ops("publish", "/arm/command")[0].message["msg"]
        assert msg["joint_names"] == list(sawyer.joint_names)
        point = msg["points"][0]
        assert np.allclose(point["positions"], q) and np.allclose(point["velocities"], 0.1)
        assert point["time_from_start"] == {"secs": 0, "nsecs": 50_000_000}
    finally:
        bridge.close()
    assert not bridge.status().connected


def test_no_server_means_not_connected_and_nothing_sent(sawyer):
    from conftest import free_port

    bridge = RosBridge(sawyer.joint_names, RosBridgeConfig(port=free_port(),
                                                           connect_timeout_s=0.3))
    bridge.open()
    try:
        assert _wait(lambda: "no rosbridge" in (bridge.status().error or ""), 5.0), \
            "the failed connection was not reported"
        bridge.send(np.zeros(7), np.zeros(7))
        status = bridge.status()
        assert not status.connected and status.commands_sent == 0
        assert "no rosbridge" in status.error
    finally:
        bridge.close()


def test_bad_mode_lists_the_choices():
    with pytest.raises(ConfigError, match="sawyer, trajectory"):
        RosBridgeConfig(mode="velocity")


@pytest.mark.slow
def test_reconnect_attempts_back_off(sawyer):
    """A port that accepts and drops every connection: the attempts spread out, each
    backoff twice the last up to reconnect_max_s (waited on the bridge's clock, read as
    each attempt starts: the port's accept may lag behind on a busy machine)."""
    import socket
    import threading

    from conftest import free_port
    from fake_clock import FakeClock

    port = free_port()
    listener = socket.create_server(("127.0.0.1", port))
    listener.settimeout(0.1)
    clock = FakeClock(t0_s=0.0)
    accepted: list[float] = []
    stop = threading.Event()

    def accept_and_drop():
        while not stop.is_set():
            try:
                conn, _ = listener.accept()
            except TimeoutError:
                continue
            accepted.append(clock.now())
            conn.close()

    thread = threading.Thread(target=accept_and_drop, daemon=True)
    thread.start()
    config = RosBridgeConfig(port=port, connect_timeout_s=0.2, reconnect_initial_s=0.2,
                             reconnect_max_s=0.8)
    bridge = RosBridge(sawyer.joint_names, config, clock=clock)
    attempts: list[float] = []
    connect_once = bridge._connect_once

    def attempt() -> bool:
        attempts.append(clock.now())
        return connect_once()
    bridge._connect_once = attempt
    bridge.open()
    try:
        assert _wait(lambda: len(attempts) >= 6 and len(accepted) >= 5, 20.0), \
            f"{len(attempts)} attempts, {len(accepted)} reached the port"
        assert not bridge.status().connected
    finally:
        bridge.close()
        stop.set()
        thread.join(1)
        listener.close()
    # Each failed attempt (connect_timeout_s of real time) is followed by 0.2, 0.4, 0.8,
    # 0.8 … s of backoff: doubling, capped at reconnect_max_s.
    assert np.diff(attempts[:6]) == pytest.approx([0.2, 0.4, 0.8, 0.8, 0.8], abs=1e-9)
