"""A real robot over rosbridge (websocket, JSON; roslibpy's asyncio transport).

Sawyer mode publishes ``intera_core_msgs/JointCommand`` (mode 1, position) on
``/robot/limb/right/joint_command`` and reads ``sensor_msgs/JointState`` from
``/robot/joint_states``. Generic mode publishes ``trajectory_msgs/JointTrajectory`` (one
point) on a configurable topic. The control loop calls :meth:`RosBridge.send` once per tick
(100 Hz); :meth:`RosBridge.hold` stops publishing at once, so the robot's own command
timeout holds it. A supervisor thread reconnects with exponential backoff; commands are
never queued while the link is down (a reconnect never replays old commands).
"""

from __future__ import annotations

import logging
import threading
import time
from dataclasses import dataclass

import numpy as np
import roslibpy

from app.checks import Bound, check_ranges
from app.errors import ConfigError, choices_message
from app.robot.bridges.base import BridgeStatus
from app.worker import Clock, Worker

LOGGER = logging.getLogger(__name__)


class _OwnRetryFilter(logging.Filter):
    """Drops roslibpy's "Exceeded max reconnect retries (0); giving up": its retry is
    switched off on purpose (see :class:`RosBridge`), ours goes on, so the line misleads."""

    def filter(self, record: logging.LogRecord) -> bool:
        return "max reconnect retries (0)" not in record.getMessage()


def _quiet_roslibpy_retry() -> None:
    logger = logging.getLogger("roslibpy")
    if not any(isinstance(f, _OwnRetryFilter) for f in logger.filters):
        logger.addFilter(_OwnRetryFilter())

ROS_BRIDGE_MODES = ("sawyer", "trajectory")
SAWYER_POSITION_MODE = 1


@dataclass(frozen=True)
class RosBridgeConfig:
    """Settings of :class:`RosBridge`.

    host, port: the rosbridge server (rosbridge_server's default port is 9090).
    mode: "sawyer" (intera JointCommand) or "trajectory" (JointTrajectory).
    command_topic: topic for the commands; None picks the mode's default.
    state_topic: ``sensor_msgs/JointState`` topic to read the measured joints from.
    trajectory_time_s: ``time_from_start`` of the single trajectory point, [s].
    state_timeout_s: joint states older than this, in [s], count as unknown.
    connect_timeout_s: how long one connection attempt may take, [s].
    reconnect_initial_s, reconnect_max_s: backoff between attempts, doubling from the
        first to the second, [s].
    """

    host: str = "127.0.0.1"
    port: int = 9090
    mode: str = "sawyer"
    command_topic: str | None = None
    state_topic: str = "/robot/joint_states"
    trajectory_time_s: float = 0.05
    state_timeout_s: float = 0.5
    connect_timeout_s: float = 2.0
    reconnect_initial_s: float = 0.2
    reconnect_max_s: float = 5.0

    def __post_init__(self) -> None:
        if self.mode not in ROS_BRIDGE_MODES:
            raise ConfigError(choices_message("ROS bridge mode", self.mode, ROS_BRIDGE_MODES))
        check_ranges(self, {"port": Bound(1, 65535, integer=True),
                            "reconnect_initial_s": Bound(0.0, low_open=True, unit="s")})
        if not self.reconnect_initial_s <= self.reconnect_max_s:
            raise ConfigError("need 0 < reconnect_initial_s <= reconnect_max_s [s]")

    @classmethod
    def from_url(cls, url: str) -> RosBridgeConfig:
        """The settings for ``ws://HOST:PORT`` (port 9090 when absent); other fields default."""
        from urllib.parse import urlparse

        parsed = urlparse(url)
        if parsed.scheme not in ("ws", "wss") or not parsed.hostname:
            raise ConfigError(f"rosbridge URL {url!r} must look like ws://HOST:PORT")
        return cls(host=parsed.hostname, port=parsed.port or 9090)

    @property
    def topic(self) -> str:
        """The command topic in use."""
        if self.command_topic:
            return self.command_topic
        return "/robot/limb/right/joint_command" if self.mode == "sawyer" else "/joint_trajectory"

    @property
    def message_type(self) -> str:
        """The ROS type of the command messages."""
        return ("intera_core_msgs/JointCommand" if self.mode == "sawyer"
                else "trajectory_msgs/JointTrajectory")


def _stamp(t_s: float) -> dict[str, int]:
    secs = int(t_s)
    return {"secs": secs, "nsecs": int((t_s - secs) * 1e9)}


class RosBridge:
    """Joint commands to a ROS robot through rosbridge.

    joint_names: the controlled joints, in the order of the vectors passed to ``send``.
    clock: where the supervisor waits out its reconnect backoff (the real clock by
        default; tests pass a fake one).
    """

    name = "ros"
    needs_measured_start = True

    def __init__(self, joint_names: tuple[str, ...] | list[str],
                 config: RosBridgeConfig | None = None, clock: Clock | None = None) -> None:
        self.config = config or RosBridgeConfig()
        self.joint_names = tuple(joint_names)
        _quiet_roslibpy_retry()
        self._lock = threading.Lock()
        self._ros: roslibpy.Ros | None = None
        self._command: roslibpy.Topic | None = None
        self._link_up = False
        self._publishing = False
        self._sent = 0
        self._seq = 0
        self._error: str | None = None
        self._measured: np.ndarray | None = None
        self._measured_at: float | None = None
        self._connections = 0
        self._worker = Worker("ros-bridge", self._supervise_once, on_error=self._supervisor_failed,
                              clock=clock)
        self._delay_s = self.config.reconnect_initial_s
        self._lost = threading.Event()

    # -- lifecycle -------------------------------------------------------------------

    def open(self) -> None:
        """Start the supervisor thread that connects and reconnects; returns at once."""
        if self._worker.running:
            return
        self._delay_s = self.config.reconnect_initial_s
        self._worker.start()

    def close(self) -> None:
        """Stop publishing, disconnect and stop the supervisor."""
        self.hold()
        self._worker.request_stop()
        self._lost.set()
        self._worker.join(timeout_s=5.0)
        self._drop()

    def wait_connected(self, timeout_s: float) -> bool:
        """Block up to ``timeout_s`` [s] until the link is up; returns whether it is."""
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            if self._link_up:
                return True
            time.sleep(0.01)
        return self._link_up

    @property
    def connections(self) -> int:
        """How many times the link came up since ``open``."""
        return self._connections

    def _supervise_once(self) -> None:
        """One round of the supervisor: connect, stay while the link is up, then back off
        (doubling from ``reconnect_initial_s`` to ``reconnect_max_s``)."""
        if self._connect_once():
            self._delay_s = self.config.reconnect_initial_s
            # The close event normally ends this wait; the poll catches a close that
            # happened before the listener was in place.
            while not self._lost.wait(0.1):
                ros = self._ros
                if ros is None or not ros.is_connected:
                    break
            self._drop()
            if self._worker.stopping:
                return
            LOGGER.warning("rosbridge link to %s:%d lost; reconnecting",
                           self.config.host, self.config.port)
        if self._worker.wait(self._delay_s):
            return
        self._delay_s = min(self._delay_s * 2.0, self.config.reconnect_max_s)

    def _supervisor_failed(self, exc: Exception) -> None:
        """A round failed outside the link's own handling: report it, drop the link and
        try again after the backoff."""
        LOGGER.error("rosbridge supervisor failed: %s: %s", type(exc).__name__, exc,
                     exc_info=exc)
        self._error = f"{type(exc).__name__}: {exc}"
        self._drop()
        if not self._worker.wait(self._delay_s):
            self._delay_s = min(self._delay_s * 2.0, self.config.reconnect_max_s)

    def _connect_once(self) -> bool:
        cfg = self.config
        self._lost.clear()
        ready = threading.Event()
        ros = roslibpy.Ros(host=cfg.host, port=cfg.port, transport="asyncio")
        # Reconnection is ours (with backoff, re-advertising); the factory must not retry.
        ros.factory.maxRetries = 0
        ros.on_ready(ready.set, run_in_thread=False)
        if not ready.wait(cfg.connect_timeout_s) or self._worker.stopping:
            self._error = f"no rosbridge at ws://{cfg.host}:{cfg.port}"
            self._discard(ros)
            return False
        ros.on("close", lambda _proto: self._on_close())
        command = roslibpy.Topic(ros, cfg.topic, cfg.message_type, queue_size=1,
                                 reconnect_on_close=False)
        command.advertise()
        state = roslibpy.Topic(ros, cfg.state_topic, "sensor_msgs/JointState",
                               queue_length=1, reconnect_on_close=False)
        state.subscribe(self._on_joint_state)
        with self._lock:
            self._ros, self._command = ros, command
            self._link_up = True
            self._error = None
            self._connections += 1
        return True

    def _on_close(self) -> None:
        with self._lock:
            self._link_up = False
        self._lost.set()

    @staticmethod
    def _discard(ros: roslibpy.Ros) -> None:
        # A connection that comes up after we gave up on it closes itself at once.
        ros.factory.on("ready", lambda proto: proto.send_close())
        try:
            ros.close(timeout=0.5)
        except roslibpy.core.RosTimeoutError:
            pass

    def _drop(self) -> None:
        with self._lock:
            ros, self._ros, self._command = self._ros, None, None
            self._link_up = False
        if ros is not None:
            self._discard(ros)

    # -- commands --------------------------------------------------------------------

    def _message(self, q: np.ndarray, qd: np.ndarray) -> dict:
        self._seq += 1
        header = {"seq": self._seq, "stamp": _stamp(time.time()), "frame_id": ""}
        if self.config.mode == "sawyer":
            return {"header": header, "mode": SAWYER_POSITION_MODE,
                    "names": list(self.joint_names), "position": [float(v) for v in q]}
        return {
            "header": header,
            "joint_names": list(self.joint_names),
            "points": [{
                "positions": [float(v) for v in q],
                "velocities": [float(v) for v in qd],
                "time_from_start": _stamp(self.config.trajectory_time_s),
            }],
        }

    def send(self, q: np.ndarray, qd: np.ndarray) -> None:
        """Publish one command; dropped (never queued) while the link is down."""
        with self._lock:
            command, up = self._command, self._link_up
            if command is None or not up:
                self._publishing = False
                return
            message = roslibpy.Message(self._message(np.asarray(q), np.asarray(qd)))
            self._publishing = True
            self._sent += 1
        command.publish(message)

    def hold(self) -> None:
        """Stop publishing now; the robot's command timeout holds it."""
        with self._lock:
            self._publishing = False

    # -- state -----------------------------------------------------------------------

    def _on_joint_state(self, msg: dict) -> None:
        names, positions = msg.get("name") or [], msg.get("position") or []
        lookup = dict(zip(names, positions))
        if not all(n in lookup for n in self.joint_names):
            return
        q = np.array([float(lookup[n]) for n in self.joint_names])
        if np.all(np.isfinite(q)):
            with self._lock:
                self._measured, self._measured_at = q, time.monotonic()

    def measured_q(self) -> np.ndarray | None:
        """(n,) the latest ``/robot/joint_states`` positions in [rad]; None when there is
        none younger than ``state_timeout_s``."""
        with self._lock:
            if self._measured is None or self._measured_at is None:
                return None
            if time.monotonic() - self._measured_at > self.config.state_timeout_s:
                return None
            return self._measured.copy()

    def status(self) -> BridgeStatus:
        """Connected, publishing, commands sent, last link error."""
        with self._lock:
            return BridgeStatus(self.name, self._link_up, self._publishing and self._link_up,
                                self._sent, None if self._link_up else self._error)
