"""Typed answers of the Hands-Free HTTP API (immutable snapshots of one response).

Lengths in [m] in the robot frame R, angles in [rad], times in [ms] unless named
otherwise; each keeps the server's JSON as ``raw`` for fields not modelled here.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any


def _floats(value: Any) -> tuple[float, ...] | None:
    return None if value is None else tuple(float(v) for v in value)


@dataclass(frozen=True)
class Settings:
    """The operator's settings after a command: ``mode``, ``frames_to_pick`` (N),
    ``scale`` (K_s), ``enabled`` (the deadman), ``estop`` (latched)."""

    mode: str
    frames_to_pick: int
    scale: float
    enabled: bool
    estop: bool

    @classmethod
    def from_json(cls, body: Mapping[str, Any]) -> Settings:
        return cls(mode=str(body["mode"]), frames_to_pick=int(body["frames_to_pick"]),
                   scale=float(body["scale"]), enabled=bool(body["enabled"]),
                   estop=bool(body["estop"]))


@dataclass(frozen=True)
class RobotState:
    """The robot in one snapshot: joint angles ``q`` [rad] by ``joint_names``, the tool
    point ``tool_R`` and the target ``target_R`` [m] (None while holding with none),
    ``enabled``, ``estop`` (latched), ``holding`` and its ``reason``."""

    joint_names: tuple[str, ...]
    q: tuple[float, ...]
    tool_R: tuple[float, ...] | None
    target_R: tuple[float, ...] | None
    enabled: bool
    estop: bool
    holding: bool
    reason: str

    @classmethod
    def from_json(cls, body: Mapping[str, Any]) -> RobotState:
        return cls(joint_names=tuple(body["joint_names"]), q=_floats(body["q"]) or (),
                   tool_R=_floats(body.get("tool_R")), target_R=_floats(body.get("target_R")),
                   enabled=bool(body["enabled"]), estop=bool(body["estop"]),
                   holding=bool(body["holding"]), reason=str(body.get("reason") or ""))


@dataclass(frozen=True)
class State:
    """``GET /api/state``: the app's newest snapshot.

    seq: the snapshot's number (grows by one per processed frame).
    gesture: the recognised gesture ("open", "index", "fist", "pinch", "none").
    hands: hands seen in the frame. end_to_end_ms: frame capture → robot command [ms]
    (None before the first command). latencies_ms: per pipeline stage [ms]. fps: the
    smoothed frame rate [1/s]. control_held / control_by: whether anyone holds control and
    who ("viewer #2", "an HTTP client"). settings: the operator's settings.
    """

    seq: int
    frame_index: int | None
    gesture: str
    hands: int
    robot: RobotState
    end_to_end_ms: float | None
    latencies_ms: Mapping[str, float]
    fps: float
    errors: tuple[str, ...]
    control_held: bool
    control_by: str | None
    settings: Settings
    raw: Mapping[str, Any] = field(repr=False, compare=False)

    @classmethod
    def from_json(cls, body: Mapping[str, Any]) -> State:
        control = body.get("control") or {}
        e2e = body.get("end_to_end_ms")
        return cls(seq=int(body["seq"]), frame_index=body.get("frame_index"),
                   gesture=str(body["gesture"]), hands=len(body.get("hands") or ()),
                   robot=RobotState.from_json(body["robot"]),
                   end_to_end_ms=None if e2e is None else float(e2e),
                   latencies_ms={k: float(v) for k, v in body["latencies_ms"].items()},
                   fps=float(body["fps"]), errors=tuple(body.get("errors") or ()),
                   control_held=bool(control.get("held")), control_by=control.get("by"),
                   settings=Settings.from_json(body["settings"]), raw=body)


@dataclass(frozen=True)
class RecordStatus:
    """``/api/record``: ``recording``, the current (or next) ``episode_index``, its
    ``task``, ``elapsed_s`` [s], ``frames`` queued, episodes ``saved`` and ``discarded``
    this session, frames ``dropped`` by a writer that fell behind, its ``last_error``."""

    recording: bool
    episode_index: int
    task: str
    elapsed_s: float
    frames: int
    saved: int
    discarded: int
    dropped: int
    last_error: str

    @classmethod
    def from_json(cls, body: Mapping[str, Any]) -> RecordStatus:
        if body.get("enabled") is False:
            return cls(False, 0, "", 0.0, 0, 0, 0, 0, "recording is off: start the app "
                       "with --dataset DIR")
        return cls(recording=bool(body["recording"]), episode_index=int(body["episode_index"]),
                   task=str(body["task"]), elapsed_s=float(body["elapsed_s"]),
                   frames=int(body["frames"]), saved=int(body["saved"]),
                   discarded=int(body["discarded"]), dropped=int(body["dropped"]),
                   last_error=str(body["last_error"]))


@dataclass(frozen=True)
class FrameResult:
    """``POST /api/frame``: the frame was ``accepted``; the push source's ``frames``
    received and ``dropped`` so far."""

    accepted: bool
    frames: int
    dropped: int
