"""The pipeline worker's per-frame step with the real Commander and fake mapper/robot."""

from __future__ import annotations

import dataclasses

import numpy as np
from apphelpers import PixelMapper, RecordingRobot, wait_until

from app.config import SourceConfig
from app.gestures.commander import Commander
from app.gestures.config import CommanderConfig
from app.sim import DemoSource
from app.sources import ScriptedFrame, SourceStats
from app.teleop.loop import Pipeline
from app.teleop.ports import Stages
from app.types import INDEX_TIP

WAIT_S = 6.0
"""The worker's longest wait for a frame in the source-switch test [s]."""


class _Source:
    name = "fake"
    is_demo = False
    stats = SourceStats()


def test_snapshot_shows_the_hand_the_commander_drives():
    """With two hands, the fingertip and the AR hand of the snapshot are those of the hand
    the commander selected (here the left one, although the right is more present)."""
    _, right = DemoSource(SourceConfig()).render(0.0)
    left = dataclasses.replace(right, keypoints_px=right.keypoints_px + np.float32(40.0),
                               handedness="Left", presence=0.6, track_id=1)
    pipeline = Pipeline(_Source(), Stages(None, Commander(CommanderConfig(hand="Left")),
                                          PixelMapper(), RecordingRobot()))
    frame = ScriptedFrame(image_bgr=np.zeros((480, 640, 3), np.uint8), timestamp_s=1.0,
                          index=0, hands=(right, left))
    snap = pipeline._process(frame, t_taken=1.0)
    np.testing.assert_array_equal(snap.fingertip_px, left.keypoints_px[INDEX_TIP])
    np.testing.assert_allclose(snap.hand_R[:, :2], left.keypoints_px / 1000.0, rtol=1e-6)


def test_switching_source_is_no_stall():
    """The worker waiting on the old source when it is switched moves to the new one at
    once and reports no 'no frames' error for the stopped source."""
    import threading
    import time

    from app.config import PipelineConfig

    config = SourceConfig(fps=30.0)
    snaps = []
    pipeline = Pipeline(DemoSource(config),
                        Stages(None, Commander(CommanderConfig()), PixelMapper(), RecordingRobot()),
                        PipelineConfig(frame_wait_s=WAIT_S))
    pipeline.add_listener(snaps.append)
    pipeline.start()
    try:
        wait_until(lambda: snaps, 5.0, "a first snapshot", poll_s=0.01)
        new = DemoSource(config)
        new.name = "demo (new)"
        got_new = threading.Event()
        pipeline.add_listener(lambda s: s.frame is not None and s.frame.source == new.name
                              and got_new.set())
        switched = time.monotonic()
        pipeline.switch_source(new)
        assert got_new.wait(2 * WAIT_S)
        # a worker still waiting on the old source would take the whole wait; a prompt
        # switch takes a frame or two, however busy the machine
        assert time.monotonic() - switched < WAIT_S / 2, "the worker kept waiting on the " \
            "old source"
    finally:
        pipeline.stop()
    assert not [s.errors for s in snaps if s.errors]
