"""The HUD: fixed-height rows in plain words, read at a glance.

Each row is one line of HTML (no wrapping, an ellipsis when too long, the full text and
the term's meaning as a hover hint), so the HUD never changes height and nothing below it
moves. The frame rate is smoothed; the end-to-end latency (frame capture → robot command)
has a short sparkline of its recent values.
"""

from __future__ import annotations

from collections import deque

import numpy as np

from app.seam.snapshot import STAGES, StateSnapshot
from app.security.page_text import html_text

ROW_HEIGHT_PX = 22
"""Height of every HUD row [px]."""

_STAGE_WORDS = {"capture": "wait for frame", "perception": "hand tracking",
                "gestures": "gestures", "mapping": "mapping", "handover": "hand-over",
                "send": "to robot command"}


class RateSmoother:
    """Frames per second from frame times, smoothed (exponential average of the frame
    interval), falling toward 0 when frames stop.

    alpha: weight of the newest interval (0..1].
    """

    def __init__(self, alpha: float = 0.1) -> None:
        self._alpha = alpha
        self._interval_s: float | None = None
        self._last_s: float | None = None

    def add(self, t_s: float) -> None:
        """A new frame at ``t_s`` [s] (monotonic clock)."""
        if self._last_s is not None and t_s > self._last_s:
            dt = t_s - self._last_s
            self._interval_s = dt if self._interval_s is None else (
                self._alpha * dt + (1.0 - self._alpha) * self._interval_s)
        self._last_s = t_s

    def fps(self, now_s: float) -> float:
        """The smoothed rate [Hz] at ``now_s``; the gap since the last frame counts once
        it is longer than the usual interval."""
        if self._interval_s is None or self._last_s is None:
            return 0.0
        return 1.0 / max(self._interval_s, now_s - self._last_s, 1e-6)


def sparkline_svg(values: list[float], width: int = 90, height: int = 16) -> str:
    """A small inline SVG polyline of ``values`` (oldest first), scaled to their range."""
    if len(values) < 2:
        return f'<svg width="{width}" height="{height}"></svg>'
    v = np.asarray(values, float)
    lo, hi = float(v.min()), float(v.max())
    span = max(hi - lo, 1e-9)
    xs = np.linspace(0, width, len(v))
    ys = height - 1 - (v - lo) / span * (height - 2)
    pts = " ".join(f"{x:.1f},{y:.1f}" for x, y in zip(xs, ys))
    return (f'<svg data-testid="hf-sparkline" width="{width}" height="{height}" '
            f'style="vertical-align:middle"><polyline points="{pts}" fill="none" '
            f'stroke="#2b6cb0" stroke-width="1.5"/></svg>')


def _row(label: str, value: str, hint: str, extra: str = "") -> str:
    return (f'<div title="{html_text(hint)}" style="height:{ROW_HEIGHT_PX}px;'
            f'line-height:{ROW_HEIGHT_PX}px;padding:0 12px;white-space:nowrap;overflow:hidden;'
            f'text-overflow:ellipsis;font-size:13px;">'
            f'<b style="display:inline-block;width:86px;">{html_text(label)}</b>'
            f'{extra}{html_text(value)}</div>')


def robot_words(snap: StateSnapshot) -> str:
    """The robot's state and how close the tool is to its target, in plain words."""
    robot = snap.robot
    state = ("stopped: e-stop latched" if robot.estop else
             "disabled: deadman off" if not robot.enabled else
             f"holding: {robot.reason}" if robot.holding else "moving")
    ik = snap.ik
    if ik is None or not np.isfinite(ik.error_m):
        return state
    reach = f"tool {ik.error_m * 1e3:.0f} mm from target"
    if ik.clipped:
        reach += ", target outside the workspace: stopped at its edge"
    if not ik.reachable:
        reach += ", out of reach: nearest pose"
    return f"{state} · {reach}"


class Hud:
    """Turns snapshots into the HUD's HTML, keeping the smoothed rate and the latency
    history (``history`` values)."""

    def __init__(self, history: int = 60) -> None:
        self._rate = RateSmoother()
        self._latency: deque[float] = deque(maxlen=history)
        self._last_seq = -1

    def add(self, snap: StateSnapshot) -> None:
        """Take a new snapshot's frame time and latency (once per snapshot)."""
        if snap.seq == self._last_seq or snap.frame is None:
            return
        self._last_seq = snap.seq
        self._rate.add(snap.time_s)
        e2e = snap.end_to_end_ms
        if e2e is not None and np.isfinite(e2e):
            self._latency.append(e2e)

    @property
    def latency_history_ms(self) -> list[float]:
        """Recent end-to-end latencies [ms], oldest first."""
        return list(self._latency)

    def fps(self, now_s: float) -> float:
        """The smoothed frame rate [Hz]."""
        return self._rate.fps(now_s)

    def html(self, snap: StateSnapshot, now_s: float) -> str:
        """The HUD's rows for ``snap`` at ``now_s`` [s]."""
        g = snap.gesture
        k, n = g.progress
        gesture = f"{g.gesture.value.upper()} · {g.status}"
        stages = ", ".join(f"{_STAGE_WORDS[s]} {snap.latencies_ms[s]:.0f} ms"
                           for s in STAGES if s in snap.latencies_ms)
        e2e = snap.end_to_end_ms
        latency = "—" if e2e is None else f"{e2e:.0f} ms"
        stats = snap.source_stats
        rows = [
            _row("Gesture", gesture, "The gesture seen now and what it does. Open hand: arm; "
                 "index held still for N frames: pick a target; fist: stop; pinch: gripper."),
            _row("Pick", f"{k} of {n} still frames", "N: still index frames needed to "
                 "pick a target (discrete mode)"),
            _row("Robot", robot_words(snap), "What the robot does now and how far the tool "
                 "is from the target the IK (inverse kinematics) works toward"),
            _row("Gripper", "closed" if g.gripper_closed else "open",
                 "Toggled by each pinch (thumb to index)"),
            _row("Frame rate", f"{self.fps(now_s):.0f} fps · {snap.source} "
                 f"({stats.status}, {stats.dropped} bad frames)",
                 "Camera frames processed per second (smoothed)"),
            _row("Latency", f" {latency}", "From frame capture to the robot command: "
                 + (stages or "no robot command yet"),
                 extra=sparkline_svg(self.latency_history_ms)),
        ]
        return f'<div data-testid="hf-hud">{"".join(rows)}</div>'
