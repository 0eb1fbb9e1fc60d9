"""Settings of the gesture stage, as frozen dataclasses with units in every field."""

from __future__ import annotations

from dataclasses import dataclass, field

from app.checks import Bound, check_ranges, check_value
from app.errors import ConfigError, choices_message

COMMANDER_MODES = ("discrete", "continuous")
HAND_CHOICES = ("Right", "Left", "any")
CLASSIFIERS = ("robust", "paper")


@dataclass(frozen=True)
class ClassifierConfig:
    """Thresholds of :class:`app.gestures.GestureClassifier`.

    min_presence: hands with ``presence`` below this in [0, 1] are NONE.
    extended_curl_deg: a long finger is extended when its summed joint flexion is below this
        in [deg] and its reach is above ``extended_reach``.
    curled_curl_deg: a long finger is curled when its flexion is above this in [deg] or its
        reach is below ``curled_reach``.
    extended_reach: fingertip/knuckle distance ratio from the wrist above which a finger can
        be extended (about 2 when straight).
    curled_reach: ratio below which a finger is curled whatever its angles.
    straight_reach: ratio above which a finger is extended whatever its angles (only a
        straight finger reaches that far; keeps noisy joint angles from spoiling it).
    thumb_extended_curl_deg: the thumb is extended when its MCP+IP flexion is below this in
        [deg], its reach above ``thumb_extended_reach`` and its tip farther than
        ``thumb_out_of_palm`` palm sizes from the pinky knuckle.
    thumb_extended_reach: thumb tip/MCP distance ratio from the wrist.
    thumb_out_of_palm: in palm sizes.
    pinch_gap: thumb and index tips closer than this, in palm sizes, make a PINCH.
    pinch_min_index_reach: in a PINCH the index is not curled into the palm: its reach is at
        least this.
    """

    min_presence: float = 0.5
    extended_curl_deg: float = 75.0
    curled_curl_deg: float = 110.0
    extended_reach: float = 1.45
    curled_reach: float = 1.2
    straight_reach: float = 1.7
    thumb_extended_curl_deg: float = 60.0
    thumb_extended_reach: float = 1.4
    thumb_out_of_palm: float = 0.85
    pinch_gap: float = 0.2
    pinch_min_index_reach: float = 0.4

    def __post_init__(self) -> None:
        check_ranges(self, {"min_presence": Bound(0.0, 1.0),
                            "pinch_gap": Bound(0.0, low_open=True, unit="palm sizes")})
        if self.extended_curl_deg > self.curled_curl_deg:
            raise ConfigError("extended_curl_deg must not exceed curled_curl_deg "
                              f"({self.extended_curl_deg} > {self.curled_curl_deg})")
        if self.curled_reach > self.extended_reach:
            raise ConfigError("curled_reach must not exceed extended_reach "
                              f"({self.curled_reach} > {self.extended_reach})")
        if self.straight_reach < self.extended_reach:
            raise ConfigError("straight_reach must not be below extended_reach "
                              f"({self.straight_reach} < {self.extended_reach})")


@dataclass(frozen=True)
class DebounceConfig:
    """Debouncing of the per-frame gesture.

    enter_frames: consecutive frames a gesture must be seen before it is reported (k ≥ 1).
    leave_frames: consecutive frames of something else before a reported gesture is dropped
        (m ≥ 1); shorter glitches are ignored.
    """

    enter_frames: int = 3
    leave_frames: int = 3

    def __post_init__(self) -> None:
        check_ranges(self, {"enter_frames": Bound(1, integer=True, symbol="k"),
                            "leave_frames": Bound(1, integer=True, symbol="m")})


@dataclass(frozen=True)
class OneEuroConfig:
    """One Euro filter (Casiez et al. 2012) of the fingertip.

    min_cutoff_hz: cutoff frequency in [Hz] when the fingertip is still (less = smoother).
    beta: cutoff increase per unit of speed, in [Hz per px/s] (more = less lag when moving).
        The defaults are tuned for a fingertip in [px] of a 640 x 480 image with about 2 px
        of tracker jitter.
    d_cutoff_hz: cutoff frequency in [Hz] of the speed estimate.
    """

    min_cutoff_hz: float = 0.05
    beta: float = 0.004
    d_cutoff_hz: float = 1.0

    def __post_init__(self) -> None:
        check_ranges(self, {"min_cutoff_hz": Bound(0.0, low_open=True, unit="Hz"),
                            "d_cutoff_hz": Bound(0.0, low_open=True, unit="Hz"),
                            "beta": Bound(0.0, unit="Hz per px/s")})


@dataclass(frozen=True)
class DepthConfig:
    """The optional Z axis: the hand's depth drives the workspace normal.

    enabled: off by default (the paper controls X and Y only).
    gain: metres of robot motion along W's normal per metre of hand motion towards the
        camera, in [m/m].
    max_offset_m: the offset along the normal is clipped to ±this, in [m].
    deadband_m: depth changes smaller than this in [m] are ignored (PnP jitter).
    """

    enabled: bool = False
    gain: float = 1.0
    max_offset_m: float = 0.10
    deadband_m: float = 0.005

    def __post_init__(self) -> None:
        check_ranges(self, {"max_offset_m": Bound(0.0, unit="m"),
                            "deadband_m": Bound(0.0, unit="m")})


@dataclass(frozen=True)
class CommanderConfig:
    """Settings of :class:`app.gestures.Commander`.

    mode: "discrete" (the paper) or "continuous" (clutch).
    frames_to_pick: N, consecutive INDEX frames averaged into one discrete target (paper: 7).
    hand: which hand drives: "Right", "Left" (MediaPipe's labels) or "any" (highest presence).
    classifier: "robust" (:class:`GestureClassifier`) or "paper" (:class:`PaperRules`).
    classifier_config: thresholds of the robust classifier.
    debounce: debouncing of the gestures; ``DebounceConfig(1, 1)`` passes them through.
    one_euro: fingertip filter of the continuous mode.
    depth: the optional Z axis.
    """

    mode: str = "discrete"
    frames_to_pick: int = 7
    hand: str = "any"
    classifier: str = "robust"
    classifier_config: ClassifierConfig = field(default_factory=ClassifierConfig)
    debounce: DebounceConfig = field(default_factory=DebounceConfig)
    one_euro: OneEuroConfig = field(default_factory=OneEuroConfig)
    depth: DepthConfig = field(default_factory=DepthConfig)

    def __post_init__(self) -> None:
        if self.mode not in COMMANDER_MODES:
            raise ConfigError(choices_message("commander mode", self.mode, COMMANDER_MODES))
        if self.hand not in HAND_CHOICES:
            raise ConfigError(choices_message("hand", self.hand, HAND_CHOICES))
        if self.classifier not in CLASSIFIERS:
            raise ConfigError(choices_message("classifier", self.classifier, CLASSIFIERS))
        validate_frames_to_pick(self.frames_to_pick)


def validate_frames_to_pick(n: int) -> int:
    """N must be an integer ≥ 1; returns it."""
    check_value("frames_to_pick", n, Bound(1, integer=True, symbol="N"))
    return int(n)
