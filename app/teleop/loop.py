"""The teleop loop, top-down: frame → hands → command → target in R → robot.

One worker thread (``Pipeline``) runs :meth:`Pipeline._process` on every new frame:

1. hands: the scripted hands of a demo frame, else ``app.perception`` (``Tracker``);
2. command: ``app.gestures`` (``GestureStage``, the Commander) selects one hand, decides;
3. target in R: ``app.geometry`` (``Mapper``) maps the command's pixels → H → W → R, all
   through one profile snapshot taken once per frame;
4. robot: ``RobotPort`` (``app.teleop.robot_port`` over ``app.robot``) follows or holds.

Threads (the design's): the source's capture thread keeps only the newest frame;
the robot's own fixed-rate control loop moves the joints; the UI and the HTTP API read
:meth:`Pipeline.snapshot`, an immutable :class:`StateSnapshot`, and never block the worker.

A stage that raises marks the snapshot with the error, the robot holds, and the worker
starts again (fresh tracker and commander state) after ``restart_backoff_s``; nothing
dies silently. The stages are duck-typed (``app.teleop.ports``) so that a test or a
benchmark can wrap one.
"""

from __future__ import annotations

import threading
import time
import traceback
from collections import deque
from collections.abc import Callable
from dataclasses import replace

import numpy as np

from app.config import PipelineConfig
from app.gestures.command import Command
from app.seam.snapshot import GestureReport, StateSnapshot
from app.sources import FrameSource, ScriptedFrame
from app.teleop.ports import GestureStage, Mapper, RobotPort, Stages, Tracker
from app.types import Frame, Hand
from app.worker import Clock, Worker


class Pipeline:
    """The worker thread and its newest snapshot.

    source: where frames come from (it is started and stopped by the pipeline).
    stages: tracker, gestures, mapper and robot (:class:`app.teleop.ports.Stages`).
    config: timing of the worker.
    clock: where the worker reads the time and waits (tests pass a fake one); frame
        timestamps must come from the same clock.
    """

    def __init__(self, source: FrameSource, stages: Stages, config: PipelineConfig | None = None,
                 clock: Clock | None = None) -> None:
        self.config = config or PipelineConfig()
        self._source = source
        self._tracker: Tracker | None = stages.tracker
        self._gestures: GestureStage = stages.gestures
        self._mapper: Mapper = stages.mapper
        self._robot: RobotPort = stages.robot
        self._lock = threading.Lock()
        self._snapshot = StateSnapshot(source=source.name, is_demo=source.is_demo)
        self._worker = Worker("pipeline-worker", self._run, on_error=self._failed, clock=clock)
        self._clock = self._worker.clock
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
        self._worker.start()

    def stop(self) -> None:
        """Stop the worker and the source; the robot holds."""
        self._worker.stop(timeout_s=5.0)
        self._source.stop()
        self._robot.hold("pipeline stopped")

    @property
    def source(self) -> FrameSource:
        """The current frame source."""
        return self._source

    @property
    def running(self) -> bool:
        """True while the worker thread is alive."""
        return self._worker.running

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
    def _failed(self, exc: Exception) -> None:
        """A stage raised: report it, hold the robot, and restart with fresh stages after
        ``restart_backoff_s``."""
        self._restarts += 1
        where = traceback.extract_tb(exc.__traceback__)[-1]
        message = (f"pipeline worker failed: {type(exc).__name__}: {exc} "
                   f"(at {where.name}, {where.filename.rsplit('/', 1)[-1]}:"
                   f"{where.lineno}); restarting")
        self._robot.hold(message)
        self._publish(replace(self._current(), errors=(message,)))
        self._worker.wait(self.config.restart_backoff_s)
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
        while not self._worker.stopping:
            if self._source is not source:  # switched: frame numbers start again
                source, last_index = self._source, -1
                self._reset_stages()
            t_wait = self._clock.now()
            frame = source.wait_newer(last_index, self.config.frame_wait_s)
            if frame is None:
                if self._source is not source:
                    continue  # switched while waiting: the old source's silence is no stall
                stats = source.stats
                reason = (f"no frames from {source.name} for {self.config.frame_wait_s:.1f} s "
                          f"(status: {stats.status}{'; ' + stats.last_error if stats.last_error else ''})")
                self._robot.hold(reason)
                self._publish(replace(self._current(), errors=(reason,), hands=(),
                                      driving_hand=None, fingertip_px=None, hand_R=None))
                # a stopped source answers at once: report it once per frame_wait_s all the same
                self._worker.wait(t_wait + self.config.frame_wait_s - self._clock.now())
                continue
            last_index = frame.index
            t_taken = self._clock.now()
            if t_taken - frame.timestamp_s > self.config.stale_frame_s:
                self._skipped += 1
                continue
            self._publish(self._process(frame, t_taken))

    def _process(self, frame: Frame, t_taken: float) -> StateSnapshot:
        """One frame, in the order it happens; returns the snapshot to publish."""
        lat: dict[str, float] = {"capture": (t_taken - frame.timestamp_s) * 1e3}
        t0 = time.perf_counter()
        # 1. frame → hands
        if isinstance(frame, ScriptedFrame):
            hands = list(frame.hands)
        elif self._tracker is None:
            raise RuntimeError("no hand tracker configured for a real frame source")
        else:
            hands = self._tracker.process(frame.image_bgr)
        t1 = time.perf_counter()
        lat["perception"] = (t1 - t0) * 1e3

        # 2. hands → command (the Commander selects one hand and decides)
        command = self._gestures.update(hands, frame.timestamp_s)
        report = GestureReport.of(command)
        driver = _selected_hand(hands, command)
        t2 = time.perf_counter()
        lat["gestures"] = (t2 - t1) * 1e3

        # 3. command → target in R, every point through one profile snapshot
        prev = self._current()
        chain = self._mapper.snapshot()
        hand_R = None
        if driver is not None:
            hand_R = chain.workspace_to_robot(chain.pixel_to_workspace(driver.keypoints_px))
        target_W = self._target_on_workspace(command, chain)
        target_R = None
        if target_W is not None:
            target_R = chain.workspace_to_robot(
                np.array([[target_W[0], target_W[1], float(command.dz_m)]]))[0]
            if not np.all(np.isfinite(target_R)):
                target_W = target_R = None
        t3 = time.perf_counter()
        lat["mapping"] = (t3 - t2) * 1e3

        # 4. target → robot: follow it, or hold
        ik = prev.ik
        if report.hold or target_R is None:
            self._robot.hold(report.status if report.hold else
                             "the fingertip does not map onto the workspace")
        else:
            ik = self._robot.set_target(target_R, frame.timestamp_s)
        t4 = time.perf_counter()
        lat["handover"] = (t4 - t3) * 1e3  # target to the controller (IK runs at 100 Hz)
        robot = self._robot.view()
        if robot.send_ms is not None:
            lat["send"] = robot.send_ms

        now = self._clock.now()
        self._frame_times.append(now)
        fps = _rate(self._frame_times, now)
        return StateSnapshot(
            time_s=now, frame=frame, source=frame.source,
            is_demo=self._source.is_demo, source_stats=self._source.stats,
            hands=tuple(hands), gesture=report, driving_hand=driver,
            fingertip_px=command.fingertip_px, target_W=target_W,
            target_R=target_R, hand_R=hand_R, ik=ik, robot=robot, latencies_ms=lat, fps=fps,
            errors=(), worker_restarts=self._restarts, skipped_stale=self._skipped)

    def _target_on_workspace(self, command: Command, chain: Mapper) -> np.ndarray | None:
        """(2,) target on W [m] for ``command`` through ``chain``, or None (hold)."""
        if command.stop or command.target_px is None:
            return None
        anchor_px = command.anchor_px
        if command.mode != "continuous":
            return chain.pixel_to_workspace(np.asarray(command.target_px).reshape(1, 2))[0]
        if anchor_px is None:
            return None  # a clutch without its anchor cannot be followed: hold
        if command.clutch_started or self._clutch_origin_W is None:
            robot = self._robot.view()
            p0 = robot.target_R if robot.target_R is not None else robot.tool_R
            self._clutch_origin_W = chain.robot_to_workspace(np.asarray(p0).reshape(1, 3))[0]
        moved = chain.pixel_to_workspace(np.vstack([command.target_px, anchor_px]))
        return self._clutch_origin_W + moved[0] - moved[1]

    def _publish(self, snap: StateSnapshot) -> None:
        with self._lock:
            self._seq += 1
            snap = replace(snap, seq=self._seq, worker_restarts=self._restarts,
                           skipped_stale=self._skipped)
            self._snapshot = snap
        for callback in self._listeners:
            callback(snap)

def _selected_hand(hands: list[Hand], command: Command) -> Hand | None:
    """The hand the commander selected this frame (``command.hand_index`` into ``hands``),
    or None when it selected none."""
    index = command.hand_index
    if index is None or not 0 <= index < len(hands):
        return None
    return hands[index]


def _rate(times: deque[float], now: float) -> float:
    recent = [t for t in times if now - t <= 1.0]
    if len(recent) < 2:
        return 0.0
    return (len(recent) - 1) / max(recent[-1] - recent[0], 1e-6)

