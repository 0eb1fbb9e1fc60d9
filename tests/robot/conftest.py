"""Fixtures of the robot tests: the Sawyer description and a fake rosbridge server.

The fake server is a real websocket server (the ``websockets`` package) on a loopback
port that speaks rosbridge protocol v2 JSON: it answers ``advertise``, ``publish``,
``subscribe``, ``unadvertise`` and ``unsubscribe`` ops, records what clients publish, and
streams ``sensor_msgs/JointState`` to subscribers of ``/robot/joint_states`` as a robot
would. It stands in for a ROS machine with rosbridge_server and a Sawyer.
"""

from __future__ import annotations

import asyncio
import json
import threading
import time
from dataclasses import dataclass, field

import pytest
from conftest import free_port  # the suite-wide tests/conftest.py
from websockets.asyncio.server import serve

from app.robot import IKSolver, RobotConfig, RobotModel, Workspace


@pytest.fixture(scope="session")
def sawyer() -> RobotConfig:
    return RobotConfig.named("sawyer")


@pytest.fixture(scope="session")
def model(sawyer) -> RobotModel:
    return RobotModel(sawyer)


@pytest.fixture(scope="session")
def workspace(sawyer) -> Workspace:
    return Workspace(sawyer.workspace)


@pytest.fixture()
def ik(model, workspace) -> IKSolver:
    return IKSolver(model, tool_axis_target=-workspace.normal_R)


@dataclass
class Received:
    """One op a client sent: arrival time in [s] (time.monotonic) and the JSON object."""

    t_s: float
    message: dict


@dataclass
class FakeRosbridge:
    """A rosbridge v2 server on 127.0.0.1:port, run in its own thread and event loop."""

    port: int
    joint_names: list[str]
    joint_positions: list[float]
    received: list[Received] = field(default_factory=list)
    connections: int = 0
    stream_joint_states: bool = True
    _loop: asyncio.AbstractEventLoop | None = None
    _server: object | None = None
    _thread: threading.Thread | None = None
    _lock: threading.Lock = field(default_factory=threading.Lock)

    def start(self) -> None:
        ready = threading.Event()

        def run() -> None:
            self._loop = asyncio.new_event_loop()
            asyncio.set_event_loop(self._loop)
            self._server = self._loop.run_until_complete(self._open())
            ready.set()
            self._loop.run_forever()
            self._loop.run_until_complete(self._loop.shutdown_asyncgens())
            self._loop.close()

        self._thread = threading.Thread(target=run, daemon=True)
        self._thread.start()
        assert ready.wait(5), "fake rosbridge did not start"

    async def _open(self):
        return await serve(self._handle, "127.0.0.1", self.port)

    def stop(self) -> None:
        if self._loop is None:
            return

        async def shutdown() -> None:
            self._server.close()
            await self._server.wait_closed()

        asyncio.run_coroutine_threadsafe(shutdown(), self._loop).result(5)
        self._loop.call_soon_threadsafe(self._loop.stop)
        self._thread.join(5)
        self._loop = None

    def ops(self, op: str, topic: str | None = None) -> list[Received]:
        with self._lock:
            return [r for r in self.received if r.message.get("op") == op
                    and (topic is None or r.message.get("topic") == topic)]

    def clear(self) -> None:
        with self._lock:
            self.received.clear()

    async def _handle(self, websocket) -> None:
        with self._lock:
            self.connections += 1
        advertised: dict[str, str] = {}
        streams: list[asyncio.Task] = []
        try:
            async for raw in websocket:
                msg = json.loads(raw)
                with self._lock:
                    self.received.append(Received(time.monotonic(), msg))
                op = msg.get("op")
                if op == "advertise":
                    advertised[msg["topic"]] = msg["type"]
                elif op == "unadvertise":
                    advertised.pop(msg["topic"], None)
                elif op == "publish" and msg["topic"] not in advertised:
                    await websocket.send(json.dumps({
                        "op": "status", "level": "error", "id": msg.get("id", ""),
                        "msg": f"publish to {msg['topic']} without advertise"}))
                elif (op == "subscribe" and msg["topic"] == "/robot/joint_states"
                      and self.stream_joint_states):
                    streams.append(asyncio.create_task(self._stream_joint_states(websocket)))
        except Exception:  # a client that vanishes mid-message is normal here
            pass
        finally:
            for task in streams:
                task.cancel()

    async def _stream_joint_states(self, websocket) -> None:
        seq = 0
        while True:
            if not self.stream_joint_states:  # the robot's state publisher went quiet
                await asyncio.sleep(0.02)
                continue
            seq += 1
            await websocket.send(json.dumps({
                "op": "publish", "topic": "/robot/joint_states",
                "msg": {"header": {"seq": seq, "stamp": {"secs": 0, "nsecs": 0}, "frame_id": ""},
                        "name": ["head_pan"] + self.joint_names,
                        "position": [0.0] + self.joint_positions,
                        "velocity": [], "effort": []}}))
            await asyncio.sleep(0.02)


class PacedReference:
    """A do-nothing 100 Hz loop paced like the control loop, run beside a measurement.

    On a busy 2-core machine a busy neighbour can delay any thread's wake-ups; the
    rate this loop achieves over the same window is what "100 Hz" can mean right now.
    """

    def __init__(self, rate_hz: float = 100.0) -> None:
        self.period = 1.0 / rate_hz
        self.ticks = 0
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)
        self._t0 = self._t1 = 0.0

    def _run(self) -> None:
        next_t = time.monotonic()
        while not self._stop.is_set():
            self.ticks += 1
            next_t += self.period
            delay = next_t - time.monotonic()
            if delay > 0:
                self._stop.wait(delay)
            elif delay < -self.period:
                next_t = time.monotonic()

    def __enter__(self) -> PacedReference:
        self._t0 = time.monotonic()
        self._thread.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self._stop.set()
        self._thread.join(2)
        self._t1 = time.monotonic()

    @property
    def rate_hz(self) -> float:
        """Ticks per second it achieved, [Hz]."""
        return self.ticks / (self._t1 - self._t0)


@pytest.fixture()
def rosbridge(sawyer):
    server = FakeRosbridge(free_port(), list(sawyer.joint_names),
                           [0.1 * (i + 1) for i in range(sawyer.n_joints)])
    server.start()
    yield server
    server.stop()
