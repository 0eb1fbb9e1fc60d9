"""The pipeline worker on a fake clock: its timing rules without sleeping through them."""

from __future__ import annotations

import threading

import numpy as np
from apphelpers import FakeClock, PixelMapper, RecordingRobot

from app.config import PipelineConfig
from app.gestures.commander import Commander
from app.gestures.config import CommanderConfig
from app.sources import ScriptedFrame, SourceStats
from app.teleop.loop import Pipeline
from app.teleop.ports import Stages
from app.worker import Worker


class _Source:
    """Hands out ``frames`` once each, then answers "no newer frame" at once."""

    name = "fake"
    is_demo = False
    stats = SourceStats(status="stopped")

    def __init__(self, frames=()) -> None:
        self._frames = list(frames)

    def start(self) -> None:
        pass

    def stop(self) -> None:
        pass

    def wait_newer(self, last_index: int, timeout_s: float):
        return self._frames.pop(0) if self._frames else None


def _run_until(pipeline: Pipeline, clock: FakeClock, done, timeout_s: float = 5.0) -> list:
    """Run the worker until ``done(snapshots)``; returns the snapshots, each with
    the clock's time when it was published: (t_s, snapshot) pairs."""
    snaps: list = []
    seen = threading.Event()

    def listen(snap) -> None:
        snaps.append((clock.now(), snap))
        if done([s for _, s in snaps]):
            seen.set()

    pipeline.add_listener(listen)
    pipeline.start()
    try:
        assert seen.wait(timeout_s), "the worker never got there"
    finally:
        pipeline.stop()
    return snaps


def _frames(snaps) -> list:
    return [s for _, s in snaps]


def _frame(index: int, t_s: float) -> ScriptedFrame:
    return ScriptedFrame(image_bgr=np.zeros((64, 64, 3), np.uint8), timestamp_s=t_s,
                         index=index, hands=())


def test_a_silent_source_is_reported_once_per_frame_wait_and_the_robot_holds():
    clock, robot = FakeClock(), RecordingRobot()
    pipeline = Pipeline(_Source(), Stages(None, Commander(CommanderConfig()), PixelMapper(), robot),
                        PipelineConfig(frame_wait_s=0.5), clock=clock)
    snaps = _run_until(pipeline, clock, lambda s: len(s) >= 3)
    stalls = [(t, s) for t, s in snaps if s.errors]
    assert len(stalls) >= 3
    assert all("no frames from fake for 0.5 s" in s.errors[0] for _, s in stalls)
    assert any(r.startswith("no frames from fake") for r in robot.holds)
    gaps = np.diff([t for t, _ in stalls[:3]])
    np.testing.assert_allclose(gaps, 0.5, atol=1e-9)


def test_frames_older_than_stale_frame_s_are_skipped_not_processed():
    clock = FakeClock(t0_s=100.0)
    old, fresh = _frame(0, 100.0 - 0.5), _frame(1, 100.0 - 0.01)
    pipeline = Pipeline(_Source([old, fresh]),
                        Stages(None, Commander(CommanderConfig()), PixelMapper(), RecordingRobot()),
                        PipelineConfig(stale_frame_s=0.2), clock=clock)
    snaps = _frames(_run_until(pipeline, clock, lambda s: any(x.frame is not None for x in s)))
    processed = [s for s in snaps if s.frame is not None and not s.errors]
    assert [s.frame.index for s in processed] == [1]
    assert processed[0].skipped_stale == 1
    assert abs(processed[0].latencies_ms["capture"] - 10.0) < 1e-6


def test_a_failing_stage_restarts_the_worker_after_the_backoff_on_its_clock():
    clock, robot = FakeClock(), RecordingRobot()

    class _Failing(Commander):
        calls = 0

        def update(self, hands, timestamp_s):
            _Failing.calls += 1
            if _Failing.calls == 1:
                raise RuntimeError("boom")
            return super().update(hands, timestamp_s)

    frames = [_frame(0, 100.0), _frame(1, 100.0)]
    pipeline = Pipeline(_Source(frames), Stages(None, _Failing(CommanderConfig()), PixelMapper(), robot),
                        PipelineConfig(restart_backoff_s=2.0, stale_frame_s=10.0), clock=clock)
    snaps = _run_until(pipeline, clock, lambda s: any(x.frame is not None for x in s))
    t_failed, failed = next((t, s) for t, s in snaps if s.errors)
    assert "pipeline worker failed: RuntimeError: boom" in failed.errors[0]
    assert any("RuntimeError: boom" in r for r in robot.holds)
    t_after, after = next((t, s) for t, s in snaps if s.frame is not None)
    assert after.frame.index == 1 and after.worker_restarts == 1
    assert t_after - t_failed >= 2.0


def test_worker_paces_its_steps_on_the_clock_and_reports_errors():
    clock, times, errors = FakeClock(), [], []
    done = threading.Event()

    def step() -> None:
        times.append(clock.now())
        if len(times) == 2:
            raise ValueError("second step fails")
        if len(times) >= 5:
            done.set()

    worker = Worker("test", step, period_s=0.25, on_error=errors.append, clock=clock)
    worker.start()
    try:
        assert done.wait(5.0)
    finally:
        worker.stop()
    assert not worker.running
    np.testing.assert_allclose(np.diff(times[:5]), 0.25, atol=1e-9)
    assert [str(e) for e in errors] == ["second step fails"]
