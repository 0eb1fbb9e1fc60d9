"""The teleoperation commander: gestures and fingertip → one :class:`Command` per frame.

Modes:

- ``discrete`` (the paper, Section III): an OPEN hand arms; then the INDEX gesture held for
  N consecutive frames (default 7) picks one target, the mean fingertip over those frames
  (eq. 11); the commander is then disarmed until the next OPEN hand.
- ``continuous`` (a clutch): once armed by an OPEN hand, holding INDEX engages the clutch
  and the target follows the fingertip through a One Euro filter, relative to where the
  clutch engaged; releasing INDEX holds. Re-engaging continues from where the robot is.

In both, FIST stops: any target is dropped and nothing moves until an OPEN hand re-arms.
PINCH toggles the gripper (not while stopped). Frames run through a :class:`Debouncer`
first; with debounce k > 1 the N frames are counted from the frame INDEX is confirmed, and
a glitch frame inside a held INDEX (the debounced gesture stays INDEX, the frame's own does
not) is skipped: it neither counts nor breaks the run. ``DebounceConfig(1, 1)`` with the
"paper" classifier reproduces the paper exactly.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import replace

import numpy as np

from app.errors import ConfigError, InvalidInputError, choices_message
from app.gestures.classifier import GestureClassifier
from app.gestures.command import Command
from app.gestures.config import (
    COMMANDER_MODES,
    CommanderConfig,
    OneEuroConfig,
    validate_frames_to_pick,
)
from app.gestures.debounce import Debouncer
from app.gestures.depth import DepthAxis, hand_position
from app.gestures.one_euro import OneEuroFilter
from app.gestures.paper_rules import PaperRules
from app.gestures.selection import hand_key, select_hand_index
from app.types import INDEX_TIP, Gesture, Hand, readonly_copy

DEPTH_FILTER = OneEuroConfig(min_cutoff_hz=0.5, beta=5.0, d_cutoff_hz=1.0)
"""One Euro settings for the PnP depth in [m] (beta in [Hz per m/s])."""


class Commander:
    """Turns tracked hands into robot commands, frame by frame.

    config: mode, N, hand choice, classifier, debounce, filter and Z axis settings.
    K: (3, 3) camera intrinsics in [px], needed only for the Z axis (PnP depth).
    """

    def __init__(self, config: CommanderConfig | None = None, K: np.ndarray | None = None) -> None:
        self.config = config or CommanderConfig()
        self.K = None if K is None else np.asarray(K, dtype=np.float64)
        self._classifier = (PaperRules() if self.config.classifier == "paper"
                            else GestureClassifier(self.config.classifier_config))
        self._debouncer = Debouncer(self.config.debounce)
        self._filter = OneEuroFilter(self.config.one_euro)
        self._depth_filter = OneEuroFilter(DEPTH_FILTER)
        self._depth_axis = DepthAxis(self.config.depth)
        self._callbacks: list[Callable[[Command], None]] = []
        self._gripper_closed = False
        self._segment = 0
        self.reset()

    # ----------------------------------------------------------------- settings
    @property
    def mode(self) -> str:
        """"discrete" or "continuous"; setting it re-starts disarmed."""
        return self.config.mode

    @mode.setter
    def mode(self, mode: str) -> None:
        if mode not in COMMANDER_MODES:
            raise ConfigError(choices_message("commander mode", mode, COMMANDER_MODES))
        self.config = replace(self.config, mode=mode)
        self.reset()

    @property
    def frames_to_pick(self) -> int:
        """N, consecutive INDEX frames per discrete target; setting it restarts the count."""
        return self.config.frames_to_pick

    @frames_to_pick.setter
    def frames_to_pick(self, n: int) -> None:
        self.config = replace(self.config, frames_to_pick=validate_frames_to_pick(n))
        self._clear_pick()

    def on_update(self, callback: Callable[[Command], None]) -> Callable[[Command], None]:
        """Call ``callback(command)`` after every frame; returns it (usable as a decorator)."""
        self._callbacks.append(callback)
        return callback

    # ----------------------------------------------------------------- state
    def reset(self) -> None:
        """Disarm, release the clutch, drop any target (the gripper state is kept)."""
        self._debouncer.reset()
        self._armed = False
        self._stopped = False
        self._target: np.ndarray | None = None
        self._target_dz = 0.0
        self._clutch = False
        self._anchor: np.ndarray | None = None
        self._clutch_dz = 0.0
        self._last_t: float | None = None
        self._hand_key: tuple[str, int] | None = None
        self._filter.reset()
        self._depth_filter.reset()
        self._clear_pick()

    def _clear_pick(self) -> None:
        self._samples: list[np.ndarray] = []
        self._sample_depths: list[float] = []

    # ----------------------------------------------------------------- frames
    def update(self, hands: Sequence[Hand], timestamp_s: float) -> Command:
        """One frame: select the hand, classify it, and step the state machine.

        hands: the tracker's hands in this frame (possibly none).
        timestamp_s: the frame's time in [s], increasing.
        """
        self._check_time(timestamp_s)
        index = select_hand_index(hands, self.config.hand)
        if index is None:
            return self._step(Gesture.NONE, None, timestamp_s, None, None)
        hand = hands[index]
        key = hand_key(hand)
        if self._hand_key is not None and key != self._hand_key:
            # Another hand took over: never carry a pick or a clutch across hands.
            self._clutch = False
            self._clear_pick()
            self._depth_filter.reset()
        self._hand_key = key
        depth = None
        if self.config.depth.enabled and self.K is not None:
            position = hand_position(hand, self.K)
            if position is not None:
                depth = float(self._depth_filter(np.array([position.depth_m]), timestamp_s)[0])
        return self._step(self._classifier.classify(hand), hand.keypoints_px[INDEX_TIP],
                          timestamp_s, depth_m=depth, handedness=hand.handedness,
                          hand_index=index, track_id=hand.track_id)

    def step(self, raw: Gesture, fingertip_px: np.ndarray | None, timestamp_s: float,
             depth_m: float | None = None, handedness: str | None = None,
             hand_index: int | None = None, track_id: int | None = None) -> Command:
        """One frame from an already classified gesture.

        raw: this frame's gesture (before debouncing).
        fingertip_px: (2,) index fingertip in [px], None when no hand is seen.
        timestamp_s: time in [s], increasing. depth_m: hand depth in [m] for the Z axis, or None.
        handedness: the hand's label ("Left" / "Right"), passed on in the Command, or None.
        hand_index, track_id: which hand of the frame it was, passed on in the Command.
        """
        self._check_time(timestamp_s)
        return self._step(raw, fingertip_px, timestamp_s, depth_m, handedness,
                          hand_index, track_id)

    def _check_time(self, timestamp_s: float) -> None:
        if not np.isfinite(timestamp_s) or (self._last_t is not None and
                                            timestamp_s <= self._last_t):
            raise InvalidInputError(f"frame timestamps must increase; got {timestamp_s} s "
                                    f"after {self._last_t} s")
        self._last_t = float(timestamp_s)

    def _step(self, raw: Gesture, fingertip_px: np.ndarray | None, timestamp_s: float,
              depth_m: float | None, handedness: str | None,
              hand_index: int | None = None, track_id: int | None = None) -> Command:
        if fingertip_px is not None:
            # One read-only copy, kept by the pick and handed to the Command: a buffer the
            # caller reuses for the next frame cannot change either.
            fingertip_px = readonly_copy(np.reshape(fingertip_px, -1))
            if fingertip_px.shape != (2,) or not np.all(np.isfinite(fingertip_px)):
                raise InvalidInputError(
                    f"fingertip_px must be 2 finite numbers, got {fingertip_px}")
        previous = self._debouncer.stable
        gesture = self._debouncer.update(raw)
        entered = gesture is not previous
        toggled = False
        new_target = False
        clutch_started = False

        if gesture is Gesture.FIST:
            self._stopped, self._armed = True, False
            self._target, self._target_dz, self._clutch = None, 0.0, False
            self._clear_pick()
        elif gesture is Gesture.OPEN:
            self._stopped, self._armed, self._clutch = False, True, False
            self._clear_pick()
            self._depth_axis.engage(depth_m if depth_m is not None else
                                    self._depth_axis.reference_m)
        elif gesture is Gesture.PINCH:
            self._clutch = False
            self._clear_pick()
            if entered and not self._stopped:
                self._gripper_closed = not self._gripper_closed
                toggled = True
        elif gesture is Gesture.INDEX and self._armed:
            if self.config.mode == "discrete":
                new_target = self._collect(raw, fingertip_px, depth_m)
            else:
                clutch_started = self._follow(fingertip_px, timestamp_s, depth_m)
        else:
            self._clutch = False
            self._clear_pick()

        continuous = self.config.mode == "continuous"
        target = self._target if not continuous else (self._filter.value if self._clutch else None)
        anchor = self._anchor if continuous and self._clutch else None
        if continuous:
            if not self._clutch:
                self._clutch_dz = 0.0
            elif depth_m is not None:
                self._clutch_dz = self._depth_axis.offset_m(depth_m)
            dz = self._clutch_dz  # a frame without depth keeps the last offset
        else:
            dz = self._target_dz if target is not None else 0.0
        command = Command(
            timestamp_s=float(timestamp_s), mode=self.config.mode, gesture=gesture,
            raw_gesture=raw, hand_present=fingertip_px is not None, handedness=handedness,
            fingertip_px=fingertip_px, armed=self._armed, stop=self._stopped,
            progress=len(self._samples), frames_to_pick=self.config.frames_to_pick,
            target_px=readonly_copy(target), new_target=new_target, clutch=self._clutch,
            clutch_started=clutch_started, anchor_px=readonly_copy(anchor),
            delta_px=readonly_copy(None if anchor is None or target is None else target - anchor),
            segment=self._segment, depth_m=depth_m, dz_m=dz,
            gripper_closed=self._gripper_closed, gripper_toggled=toggled,
            hand_index=None if fingertip_px is None else hand_index,
            track_id=None if fingertip_px is None else track_id,
        )
        for callback in self._callbacks:
            callback(command)
        return command

    def _collect(self, raw: Gesture, fingertip_px: np.ndarray | None,
                 depth_m: float | None) -> bool:
        """Discrete: add this frame's fingertip to the pick; True when the target is made."""
        if raw is not Gesture.INDEX or fingertip_px is None:
            return False
        self._samples.append(fingertip_px)
        if depth_m is not None:
            self._sample_depths.append(depth_m)
        if len(self._samples) < self.config.frames_to_pick:
            return False
        self._target = np.mean(self._samples, axis=0)
        depth = float(np.mean(self._sample_depths)) if self._sample_depths else None
        self._target_dz = self._depth_axis.offset_m(depth)
        self._armed = False
        self._clear_pick()
        self._segment += 1
        return True

    def _follow(self, fingertip_px: np.ndarray | None, timestamp_s: float,
                depth_m: float | None) -> bool:
        """Continuous: move the clutch target; True on the frame the clutch engages."""
        if fingertip_px is None:
            return False
        if not self._clutch:
            self._filter.reset()
            self._anchor = self._filter(fingertip_px, timestamp_s)
            self._depth_axis.engage(depth_m)
            self._clutch = True
            self._segment += 1
            return True
        self._filter(fingertip_px, timestamp_s)
        return False
