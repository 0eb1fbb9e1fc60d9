"""What the gesture stage tells the robot, one immutable object per frame."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from app.types import Gesture


@dataclass(frozen=True)
class Command:
    """The commander's output for one frame.

    How to drive the robot from it (the mapping px → H → W → R is the caller's):

    - ``stop``: FIST was shown. Cancel any motion in progress and stay where you are. It
      stays set (latched) until an OPEN hand re-arms; ``target_px`` is None meanwhile.
    - ``target_px`` None (``hold``): no live target; stay at the current commanded pose.
    - discrete mode: ``target_px`` is the goal, the mean fingertip (paper eq. 11) of the
      last N INDEX frames; ``new_target`` is True on the one frame it was completed. Go to
      W = (map(target_px), dz_m): on the plane, raised along its normal by ``dz_m`` (the
      hand's approach towards the camera between arming and picking; 0 with Z off).
    - continuous mode: while ``clutch`` is engaged, go to
      W = p0_W + (map(target_px) − map(anchor_px), dz_m), where ``p0_W`` is the robot's
      commanded position in W recorded on the frame with ``clutch_started``: the robot
      continues from where it was, whatever the hand's position when the clutch engaged,
      and ``dz_m`` is relative to p0's height too. ``delta_px`` is ``target_px − anchor_px``.

    Fields:
    timestamp_s: time of the frame in [s].
    mode: "discrete" or "continuous".
    gesture: the debounced gesture; raw_gesture: this frame's classification.
    hand_present: a hand was selected this frame; handedness: its label or None.
    fingertip_px: (2,) raw index fingertip (keypoint 8) in [px] this frame, or None.
    armed: an OPEN hand has armed the commander (discrete: for the next pick).
    stop: FIST stop is latched (see above).
    progress: k, consecutive INDEX frames collected so far (discrete), 0 ≤ k < N.
    frames_to_pick: N.
    target_px: (2,) target in [px] (see above) or None.
    new_target: a discrete target was completed on this frame.
    clutch: the continuous clutch is engaged; clutch_started: it engaged on this frame.
    anchor_px: (2,) filtered fingertip in [px] where the clutch engaged, or None.
    delta_px: (2,) ``target_px − anchor_px`` in [px] while clutched, or None.
    segment: number of discrete targets / clutch engagements so far.
    depth_m: the hand's depth from the camera in [m] (Z axis enabled and measurable), or None.
    dz_m: offset along W's normal in [m] (0 when the Z axis is off).
    gripper_closed: gripper state, toggled by each PINCH; gripper_toggled: on this frame.
    hand_index: position of the selected hand in this frame's ``hands`` list, or None
        (no hand selected, or a command made by ``Commander.step`` without one).
    track_id: that hand's ``Hand.track_id`` (its identity across frames), or None.
    """

    timestamp_s: float
    mode: str
    gesture: Gesture
    raw_gesture: Gesture
    hand_present: bool
    handedness: str | None
    fingertip_px: np.ndarray | None
    armed: bool
    stop: bool
    progress: int
    frames_to_pick: int
    target_px: np.ndarray | None
    new_target: bool
    clutch: bool
    clutch_started: bool
    anchor_px: np.ndarray | None
    delta_px: np.ndarray | None
    segment: int
    depth_m: float | None
    dz_m: float
    gripper_closed: bool
    gripper_toggled: bool
    hand_index: int | None = None
    track_id: int | None = None

    @property
    def hold(self) -> bool:
        """No live target: the robot stays at its current commanded pose."""
        return self.target_px is None

    @property
    def progress_fraction(self) -> float:
        """k / N in [0, 1)."""
        return self.progress / self.frames_to_pick
