"""The pipeline worker: frame → hands → gesture → target in R → IK, and its snapshots.

Threads (``../shared/design.md``): the source's capture thread keeps only the newest frame;
this module's single worker thread takes it and runs perception → gestures → mapping →
IK target; the robot's own fixed-rate control loop moves the joints; the UI and the HTTP
API read :meth:`Pipeline.snapshot`, an immutable :class:`StateSnapshot`, and never block
the worker.

A stage that raises marks the snapshot with the error, the robot holds, and the worker
starts again (fresh tracker and commander state) after ``restart_backoff_s``; nothing
dies silently. The stages are duck-typed (see the ``Protocol`` classes) so that a test or
a benchmark can wrap one.
"""

from __future__ import annotations

import threading
import time
import traceback
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from typing import Any, Protocol

import numpy as np

from app.config import PipelineConfig
from app.sources import FrameSource, ScriptedFrame, SourceStats
from app.types import INDEX_TIP, Frame, Gesture, Hand

STAGES = ("capture", "perception", "gestures", "mapping", "ik", "send")
"""Per-stage latencies reported in every snapshot, in [ms]."""


class Tracker(Protocol):
    """What the worker needs of :class:`app.perception.HandTracker`."""

    def process(self, frame_bgr: np.ndarray) -> list[Hand]: ...

    def reset(self) -> None: ...


@dataclass(frozen=True)
class GestureReport:
    """The gesture stage's decision for one frame, as the UI shows it.

    gesture: the debounced gesture of the driving hand.
    mode: ``discrete`` or ``continuous``.
    progress: (k, N) INDEX frames collected toward a discrete pick.
    armed: an OPEN hand armed the commander; stop: FIST stop is latched;
    clutch: the continuous clutch is engaged; gripper_closed: the gripper command.
    hold: no live target, the robot holds.
    status: the same in words ("armed", "picking 3/7", "clutch engaged", "stop (fist)"…).
    """

    gesture: Gesture = Gesture.NONE
    mode: str = "discrete"
    progress: tuple[int, int] = (0, 7)
    armed: bool = False
    stop: bool = False
    clutch: bool = False
    hold: bool = True
    status: str = "no hand"
    gripper_closed: bool = False

    @classmethod
    def of(cls, command) -> GestureReport:
        """Summarise an :class:`app.gestures.Command`."""
        if not command.hand_present:
            status = "no hand"
        elif command.stop:
            status = "stop (fist): show an open hand to re-arm"
        elif command.mode == "continuous":
            status = "clutch engaged: following" if command.clutch else "clutch released: holding"
        elif command.new_target:
            status = "target picked"
        elif command.progress > 0:
            status = f"picking {command.progress}/{command.frames_to_pick}"
        elif command.armed:
            status = "armed: show the index to pick a point"
        elif command.target_px is not None:
            status = "moving to target; open hand to re-arm"
        else:
            status = "show an open hand to arm"
        return cls(gesture=command.gesture, mode=command.mode,
                   progress=(int(command.progress), int(command.frames_to_pick)),
                   armed=bool(command.armed), stop=bool(command.stop),
                   clutch=bool(command.clutch), hold=command.target_px is None or command.stop,
                   status=status, gripper_closed=bool(command.gripper_closed))


class GestureStage(Protocol):
    """The commander of app.gestures: hands of one frame → one ``Command``."""

    def update(self, hands: list[Hand], timestamp_s: float): ...

    def reset(self) -> None: ...


class Mapper(Protocol):
    """Pixel → H → W → R through the calibration profile (app.geometry)."""

    def pixel_to_workspace(self, uv_px: np.ndarray) -> np.ndarray:
        """(N, 2) [px] → (N, 2) [m] on W."""
        ...

    def workspace_to_robot(self, xy_w: np.ndarray) -> np.ndarray:
        """(N, 2) [m] on W, or (N, 3) with the offset along W's normal → (N, 3) [m] in R."""
        ...

    def robot_to_workspace(self, p_r: np.ndarray) -> np.ndarray:
        """(N, 3) [m] in R → (N, 2) [m] on W."""
        ...


@dataclass(frozen=True)
class RobotView:
    """The robot as the UI shows it.

    joint_names: actuated joints in command order.
    q: (n,) joint positions in [rad].
    tool_R: (3,) tool position in [m] in R.
    target_R: (3,) the target the IK is working toward in [m], or None.
    enabled: the deadman is held.
    estop: the e-stop is latched.
    holding: the robot is holding still; ``reason`` says why.
    send_ms: time from the IK target to the first robot command that used it in [ms].
    """

    joint_names: tuple[str, ...] = ()
    q: np.ndarray = field(default_factory=lambda: np.zeros(0))
    tool_R: np.ndarray = field(default_factory=lambda: np.zeros(3))
    target_R: np.ndarray | None = None
    enabled: bool = False
    estop: bool = False
    holding: bool = True
    reason: str = ""
    send_ms: float | None = None


@dataclass(frozen=True)
class IkReport:
    """Outcome of one IK target: the joints it aims at, the error left and whether the
    target was clipped to W or unreachable (nearest pose taken)."""

    q: np.ndarray
    error_m: float
    reachable: bool = True
    clipped: bool = False


class RobotPort(Protocol):
    """The robot side (app.robot): safety, IK and the control loop behind one object."""

    def set_target(self, p_R: np.ndarray, timestamp_s: float) -> IkReport: ...

    def hold(self, reason: str) -> None: ...

    def view(self) -> RobotView: ...


@dataclass(frozen=True)
class StateSnapshot:
    """Everything the UI and the API show, at one instant; never mutated.

    seq: increases with every snapshot the worker publishes.
    time_s: when it was made, ``time.monotonic()`` [s].
    frame: the frame it was computed from (None before the first).
    source: source name; is_demo: True for the simulated operator.
    source_stats: counters of the source (frames, dropped…).
    hands: hands found (or scripted, for the demo).
    gesture: the gesture report of this frame.
    fingertip_px: (2,) index fingertip in [px] of the hand the commander drives with, or None.
    target_W: (2,) newest target on W in [m], or None; target_R: (3,) the same in R [m].
    hand_R: (21, 3) that hand's skeleton mapped onto W, in R [m] (the AR view),
        or None.
    ik: the newest IK report, or None.
    robot: the robot as of this snapshot.
    latencies_ms: per-stage times of this frame in [ms] (keys from ``STAGES``).
    fps: frames processed per second over the last second [Hz].
    errors: problems now (a failed stage, a stalled source…), in words.
    worker_restarts: how often the worker restarted after a failure.
    skipped_stale: frames skipped because they were older than ``stale_frame_s``.
    """

    seq: int = 0
    time_s: float = 0.0
    frame: Frame | None = None
    source: str = ""
    is_demo: bool = False
    source_stats: SourceStats = field(default_factory=SourceStats)
    hands: tuple[Hand, ...] = ()
    gesture: GestureReport = field(default_factory=GestureReport)
    fingertip_px: np.ndarray | None = None
    target_W: np.ndarray | None = None
    target_R: np.ndarray | None = None
    hand_R: np.ndarray | None = None
    ik: IkReport | None = None
    robot: RobotView = field(default_factory=RobotView)
    latencies_ms: dict[str, float] = field(default_factory=dict)
    fps: float = 0.0
    errors: tuple[str, ...] = ()
    worker_restarts: int = 0
    skipped_stale: int = 0

    def to_json(self) -> dict[str, Any]:
        """A JSON-ready dict (lists of floats; lengths in [m], angles in [rad], times [ms])."""

        def arr(a: np.ndarray | None) -> list | None:
            return None if a is None else np.asarray(a, dtype=float).round(6).tolist()

        s = self.source_stats
        g = self.gesture
        return {
            "seq": self.seq,
            "frame_index": None if self.frame is None else self.frame.index,
            "source": {"name": self.source, "demo": self.is_demo, "status": s.status,
                       "frames": s.frames, "dropped": s.dropped, "replaced": s.replaced,
                       "last_error": s.last_error, "reopen_attempts": s.reopen_attempts},
            "hands": [{"keypoints_px": arr(h.keypoints_px), "handedness": h.handedness,
                       "score": float(h.score), "presence": float(h.presence)}
                      for h in self.hands],
            "gesture": g.gesture.value, "mode": g.mode, "progress": list(g.progress),
            "status": g.status, "hold": g.hold, "armed": g.armed, "stop": g.stop,
            "clutch": g.clutch,
            "fingertip_px": arr(self.fingertip_px),
            "target_W": arr(self.target_W), "target_R": arr(self.target_R),
            "hand_R": arr(self.hand_R),
            "ik": None if self.ik is None else {"q": arr(self.ik.q), "error_m": self.ik.error_m,
                                                "reachable": self.ik.reachable,
                                                "clipped": self.ik.clipped},
            "robot": {"joint_names": list(self.robot.joint_names), "q": arr(self.robot.q),
                      "tool_R": arr(self.robot.tool_R), "target_R": arr(self.robot.target_R),
                      "enabled": self.robot.enabled, "estop": self.robot.estop,
                      "holding": self.robot.holding, "reason": self.robot.reason},
            "latencies_ms": {k: round(v, 3) for k, v in self.latencies_ms.items()},
            "fps": round(self.fps, 2),
            "errors": list(self.errors),
            "worker_restarts": self.worker_restarts,
            "skipped_stale": self.skipped_stale,
        }


class Pipeline:
    """The worker thread and its newest snapshot.

    source: where frames come from (it is started and stopped by the pipeline).
    tracker: finds hands in real frames; demo frames bring their own.
    gestures: classifier plus commander.
    mapper: pixel → W → R.
    robot: safety, IK and the control loop.
    config: timing of the worker.
    """

    def __init__(self, source: FrameSource, tracker: Tracker | None, gestures: GestureStage,
                 mapper: Mapper, robot: RobotPort, config: PipelineConfig | None = None) -> None:
        self.config = config or PipelineConfig()
        self._source = source
        self._tracker = tracker
        self._gestures = gestures
        self._mapper = mapper
        self._robot = robot
        self._lock = threading.Lock()
        self._snapshot = StateSnapshot(source=source.name, is_demo=source.is_demo)
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self._restarts = 0
        self._skipped = 0
        self._seq = 0
        self._frame_times: deque[float] = deque(maxlen=120)
        self._listeners: list[Callable[[StateSnapshot], None]] = []
        self._clutch_origin_W: np.ndarray | None = None

    # -- lifecycle ---------------------------------------------------------------------
    def start(self) -> None:
        """Start the source and the worker thread."""
        self._source.start()
        self._stop.clear()
        self._thread = threading.Thread(target=self._supervise, name="pipeline-worker",
                                        daemon=True)
        self._thread.start()

    def stop(self) -> None:
        """Stop the worker and the source; the robot holds."""
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=5.0)
        self._source.stop()
        self._robot.hold("pipeline stopped")

    @property
    def source(self) -> FrameSource:
        """The current frame source."""
        return self._source

    @property
    def running(self) -> bool:
        """True while the worker thread is alive."""
        return self._thread is not None and self._thread.is_alive()

    def switch_source(self, source: FrameSource) -> None:
        """Replace the frame source: the robot holds, the old source stops, the new starts;
        the worker resets the tracker and the commander before its first frame."""
        self._robot.hold("switching source")
        old = self._source
        source.start()
        with self._lock:
            self._source = source
        old.stop()

    def add_listener(self, callback: Callable[[StateSnapshot], None]) -> None:
        """Call ``callback(snapshot)`` from the worker after each published snapshot; it
        must return quickly (e.g. set an event)."""
        self._listeners.append(callback)

    # -- reading ---------------------------------------------------------------------------
    def snapshot(self) -> StateSnapshot:
        """The newest snapshot with the robot's current state; never blocks on the worker."""
        with self._lock:
            snap = self._snapshot
        return replace(snap, robot=self._robot.view(), source_stats=self._source.stats)

    # -- worker ----------------------------------------------------------------------------
    def _supervise(self) -> None:
        while not self._stop.is_set():
            try:
                self._run()
            except Exception as exc:  # noqa: BLE001 - every failure is reported and survived
                self._restarts += 1
                where = traceback.extract_tb(exc.__traceback__)[-1]
                message = (f"pipeline worker failed: {type(exc).__name__}: {exc} "
                           f"(at {where.name}, {where.filename.rsplit('/', 1)[-1]}:"
                           f"{where.lineno}); restarting")
                self._robot.hold(message)
                self._publish(replace(self._current(), errors=(message,)))
                self._stop.wait(self.config.restart_backoff_s)
                self._reset_stages()

    def _reset_stages(self) -> None:
        if self._tracker is not None:
            self._tracker.reset()
        self._gestures.reset()
        self._clutch_origin_W = None

    def _current(self) -> StateSnapshot:
        with self._lock:
            return self._snapshot

    def _run(self) -> None:
        source, last_index = self._source, -1
        while not self._stop.is_set():
            if self._source is not source:  # switched: frame numbers start again
                source, last_index = self._source, -1
                self._reset_stages()
            t_wait = time.monotonic()
            frame = source.wait_newer(last_index, self.config.frame_wait_s)
            if frame is None:
                if self._source is not source:
                    continue  # switched while waiting: the old source's silence is no stall
                stats = source.stats
                reason = (f"no frames from {source.name} for {self.config.frame_wait_s:.1f} s "
                          f"(status: {stats.status}{'; ' + stats.last_error if stats.last_error else ''})")
                self._robot.hold(reason)
                self._publish(replace(self._current(), errors=(reason,), hands=(),
                                      fingertip_px=None, hand_R=None))
                # a stopped source answers at once: report it once per frame_wait_s all the same
                self._stop.wait(max(0.0, t_wait + self.config.frame_wait_s - time.monotonic()))
                continue
            last_index = frame.index
            t_taken = time.monotonic()
            if t_taken - frame.timestamp_s > self.config.stale_frame_s:
                self._skipped += 1
                continue
            self._publish(self._process(frame, t_taken))

    def _process(self, frame: Frame, t_taken: float) -> StateSnapshot:
        lat: dict[str, float] = {"capture": (t_taken - frame.timestamp_s) * 1e3}
        t0 = time.perf_counter()
        if isinstance(frame, ScriptedFrame):
            hands = list(frame.hands)
        elif self._tracker is None:
            raise RuntimeError("no hand tracker configured for a real frame source")
        else:
            hands = self._tracker.process(frame.image_bgr)
        t1 = time.perf_counter()
        lat["perception"] = (t1 - t0) * 1e3
        command = self._gestures.update(hands, frame.timestamp_s)
        report = GestureReport.of(command)
        t2 = time.perf_counter()
        lat["gestures"] = (t2 - t1) * 1e3

        prev = self._current()
        mapper = self._mapper
        fingertip = command.fingertip_px
        driver = _driving_hand(hands, fingertip)
        hand_R = None
        if driver is not None:
            hand_R = mapper.workspace_to_robot(mapper.pixel_to_workspace(driver.keypoints_px))
        target_W = self._target_on_workspace(command, mapper)
        target_R = None
        if target_W is not None:
            target_R = mapper.workspace_to_robot(
                np.array([[target_W[0], target_W[1], float(command.dz_m)]]))[0]
            if not np.all(np.isfinite(target_R)):
                target_W = target_R = None
        t3 = time.perf_counter()
        lat["mapping"] = (t3 - t2) * 1e3

        ik = prev.ik
        if report.hold or target_R is None:
            self._robot.hold(report.status if report.hold else
                             "the fingertip does not map onto the workspace")
        else:
            ik = self._robot.set_target(target_R, frame.timestamp_s)
        t4 = time.perf_counter()
        lat["ik"] = (t4 - t3) * 1e3
        robot = self._robot.view()
        if robot.send_ms is not None:
            lat["send"] = robot.send_ms

        now = time.monotonic()
        self._frame_times.append(now)
        fps = _rate(self._frame_times, now)
        return StateSnapshot(
            time_s=now, frame=frame, source=frame.source,
            is_demo=self._source.is_demo, source_stats=self._source.stats,
            hands=tuple(hands), gesture=report, fingertip_px=fingertip, target_W=target_W,
            target_R=target_R, hand_R=hand_R, ik=ik, robot=robot, latencies_ms=lat, fps=fps,
            errors=(), worker_restarts=self._restarts, skipped_stale=self._skipped)

    def _target_on_workspace(self, command, mapper: Mapper) -> np.ndarray | None:
        """(2,) target on W [m] for ``command``, or None (hold)."""
        if command.stop or command.target_px is None:
            return None
        if command.mode != "continuous":
            return mapper.pixel_to_workspace(np.asarray(command.target_px).reshape(1, 2))[0]
        if command.clutch_started or self._clutch_origin_W is None:
            robot = self._robot.view()
            p0 = robot.target_R if robot.target_R is not None else robot.tool_R
            self._clutch_origin_W = mapper.robot_to_workspace(np.asarray(p0).reshape(1, 3))[0]
        moved = mapper.pixel_to_workspace(np.vstack([command.target_px, command.anchor_px]))
        return self._clutch_origin_W + moved[0] - moved[1]

    def _publish(self, snap: StateSnapshot) -> None:
        with self._lock:
            self._seq += 1
            snap = replace(snap, seq=self._seq, worker_restarts=self._restarts,
                           skipped_stale=self._skipped)
            self._snapshot = snap
        for callback in self._listeners:
            callback(snap)


def _driving_hand(hands: list[Hand], fingertip_px: np.ndarray | None) -> Hand | None:
    """The hand the commander selected: the one whose index tip is the command's
    ``fingertip_px`` (2,) [px], or None when it selected none."""
    if fingertip_px is None:
        return None
    return next((h for h in hands if np.array_equal(h.keypoints_px[INDEX_TIP], fingertip_px)),
                None)


def _rate(times: deque[float], now: float) -> float:
    recent = [t for t in times if now - t <= 1.0]
    if len(recent) < 2:
        return 0.0
    return (len(recent) - 1) / max(recent[-1] - recent[0], 1e-6)
