"""Debouncer: exactly k frames to enter, m frames to leave."""

from __future__ import annotations

import pytest

from app.errors import ConfigError
from app.gestures import DebounceConfig, Debouncer
from app.types import Gesture

N, O, I, F = Gesture.NONE, Gesture.OPEN, Gesture.INDEX, Gesture.FIST


def run(config: DebounceConfig, frames: list[Gesture]) -> list[Gesture]:
    d = Debouncer(config)
    return [d.update(g) for g in frames]


def test_enters_on_the_kth_consecutive_frame():
    assert run(DebounceConfig(3, 2), [O, O, O, O]) == [N, N, O, O]
    # An interruption restarts the count.
    assert run(DebounceConfig(3, 2), [O, O, N, O, O, O]) == [N, N, N, N, N, O]


def test_glitches_shorter_than_m_are_ignored_and_m_frames_leave():
    cfg = DebounceConfig(enter_frames=2, leave_frames=3)
    assert run(cfg, [I, I, N, N, I]) == [N, I, I, I, I]
    assert run(cfg, [I, I, N, N, N, N]) == [N, I, I, I, N, N]


def test_switching_needs_both_leaving_and_entering():
    cfg = DebounceConfig(enter_frames=2, leave_frames=2)
    # After 2 frames of FIST, INDEX is left and FIST (seen twice) is entered at once.
    assert run(cfg, [I, I, F, F, F]) == [N, I, I, F, F]
    cfg = DebounceConfig(enter_frames=3, leave_frames=1)
    # Leaving is immediate, entering FIST takes its 3 frames.
    assert run(cfg, [I, I, I, F, F, F]) == [N, N, I, N, N, F]


def test_one_one_passes_through():
    frames = [O, I, N, F, I, I, O]
    assert run(DebounceConfig(1, 1), frames) == frames


def test_invalid_counts_are_refused():
    with pytest.raises(ConfigError, match=r"^enter_frames \(k\) must be an integer >= 1, got 0"):
        DebounceConfig(0, 1)
    with pytest.raises(ConfigError, match=r"^leave_frames \(m\) must be an integer >= 1, got 0"):
        DebounceConfig(1, 0)
    with pytest.raises(ConfigError, match=r"enter_frames \(k\) must be an integer"):
        DebounceConfig(1.5, 1)
