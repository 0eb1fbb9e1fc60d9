"""One recorded frame: what the camera saw and what the app did with it, immutable.

Built on the pipeline's side from a published :class:`app.seam.snapshot.StateSnapshot` (which
is itself immutable), so building one copies nothing but a few small arrays; the image is
shared, never written to.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from app.types import NUM_KEYPOINTS, Gesture

if TYPE_CHECKING:
    from app.seam.snapshot import StateSnapshot

GESTURE_IDS: dict[Gesture, int] = {g: i for i, g in enumerate(Gesture)}
"""Gesture → the integer stored in ``observation.gesture`` (the enum's order)."""

GESTURE_NAMES: tuple[str, ...] = tuple(g.value for g in Gesture)


@dataclass(frozen=True)
class SceneSample:
    """What the physics scene adds to a frame (``--bridge mujoco``).

    object_names: the scene's objects, in ``environment_state`` order.
    environment_state: (7 × objects,) each object's position in R [m] and quaternion.
    success: the task's success test holds on this frame; reward: 1.0 then, else 0.0.
    image_rgb: (h, w, 3) uint8 from the scene camera (shared, read-only), or None when the
        camera is off.
    """

    object_names: tuple[str, ...]
    environment_state: np.ndarray
    success: bool
    image_rgb: np.ndarray | None = None

    @property
    def reward(self) -> float:
        return 1.0 if self.success else 0.0


@dataclass(frozen=True)
class RecordSample:
    """What one frame adds to a recording.

    t_s: capture time of the frame, ``time.monotonic()`` of the capturing process [s].
    frame_index: the source's frame number.
    image_bgr: (H, W, 3) uint8, the processed camera image (shared, read-only).
    joint_names: the arm's joints, command order.
    state_q: (n + 1,) measured joint positions [rad] and the gripper (0 open, 1 closed).
    action_q: (n + 1,) the joint command sent to the bridge [rad] and the gripper command.
    keypoints_px: (21, 2) the driving hand's keypoints [px] (``snap.driving_hand``, the
        hand the commander selected); NaN when no hand drives.
    gesture: the debounced gesture.
    target_R: (3,) the target in the robot base frame R [m]; NaN when holding.
    tool_R: (3,) the tool position in R [m].
    latencies_ms: per-stage latencies of this frame [ms].
    hud: the HUD state as JSON-ready dict (``StateSnapshot.to_json``), for MCAP.
    scene: the physics scene's part, or None without the physics.
    """

    t_s: float
    frame_index: int
    image_bgr: np.ndarray
    joint_names: tuple[str, ...]
    state_q: np.ndarray
    action_q: np.ndarray
    keypoints_px: np.ndarray
    gesture: Gesture
    target_R: np.ndarray
    tool_R: np.ndarray
    latencies_ms: dict[str, float]
    hud: dict | None = None
    scene: SceneSample | None = None

    @property
    def gesture_id(self) -> int:
        """The gesture as stored in ``observation.gesture``."""
        return GESTURE_IDS[self.gesture]


def sample_of(snap: StateSnapshot, measured_q: np.ndarray | None, gripper_closed: bool,
              with_hud: bool = False) -> RecordSample | None:
    """The sample for ``snap``, or None when it has no frame.

    measured_q: (n,) the bridge's measured joints [rad], or None (the commanded ones
        stand in: a simulated arm is where it is commanded).
    gripper_closed: the gripper command of this frame.
    """
    frame = snap.frame
    if frame is None:
        return None
    robot = snap.robot
    q_cmd = np.asarray(robot.q, dtype=np.float32)
    q_meas = q_cmd if measured_q is None else np.asarray(measured_q, dtype=np.float32)
    grip = np.float32(1.0 if gripper_closed else 0.0)
    hand = snap.driving_hand
    kp = (np.full((NUM_KEYPOINTS, 2), np.nan, np.float32) if hand is None
          else np.asarray(hand.keypoints_px, np.float32)[:, :2])
    target = (np.full(3, np.nan, np.float32) if snap.target_R is None
              else np.asarray(snap.target_R, np.float32))
    return RecordSample(
        t_s=float(frame.timestamp_s), frame_index=int(frame.index), image_bgr=frame.image_bgr,
        joint_names=tuple(robot.joint_names), state_q=np.append(q_meas, grip),
        action_q=np.append(q_cmd, grip), keypoints_px=kp, gesture=snap.gesture.gesture,
        target_R=target, tool_R=np.asarray(robot.tool_R, np.float32),
        latencies_ms=dict(snap.latencies_ms), hud=snap.to_json() if with_hud else None)
