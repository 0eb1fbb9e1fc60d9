"""What the teleop loop publishes: one immutable :class:`StateSnapshot` per frame.

The UI and the HTTP API read snapshots (``Pipeline.snapshot``) and never block the worker.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from app.gestures.command import Command
from app.sources import SourceStats
from app.types import Frame, Gesture, Hand

STAGES = ("capture", "perception", "gestures", "mapping", "handover", "send")
"""Per-stage latencies reported in every snapshot, in [ms]."""


@dataclass(frozen=True)
class GestureReport:
    """The gesture stage's decision for one frame, as the UI shows it.

    gesture: the debounced gesture of the driving hand.
    mode: ``discrete`` or ``continuous``.
    progress: (k, N) INDEX frames collected toward a discrete pick.
    armed: an OPEN hand armed the commander; stop: FIST stop is latched;
    clutch: the continuous clutch is engaged.
    hold: no live target, the robot holds.
    status: the same in words ("armed", "picking 3/7", "clutch engaged", "stop (fist)"…).
    gripper_closed: the gripper state PINCH toggles (the page opens and closes the fingers).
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
    def of(cls, command: Command) -> GestureReport:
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
    driving_hand: the hand the commander selected (one of ``hands``), or None.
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
    driving_hand: Hand | None = None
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

    @property
    def end_to_end_ms(self) -> float | None:
        """Frame capture → robot command in [ms]: the sum of this frame's stages (capture
        wait, perception, gestures, mapping, IK hand-over, the wait for the control tick
        that sent it); None before the first robot command."""
        if "send" not in self.latencies_ms:
            return None
        return float(sum(self.latencies_ms.get(s, 0.0) for s in STAGES))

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
            "gripper": {"closed": g.gripper_closed},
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
            "end_to_end_ms": (None if self.end_to_end_ms is None
                              else round(self.end_to_end_ms, 3)),
            "fps": round(self.fps, 2),
            "errors": list(self.errors),
            "worker_restarts": self.worker_restarts,
            "skipped_stale": self.skipped_stale,
        }
