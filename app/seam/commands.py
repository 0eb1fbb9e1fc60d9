"""The operator's commands, typed: what the page, the HTTP API and the keyboard ask of the
session (:meth:`app.teleop.session.TeleopSession.apply`), and who asks.

Each command checks its own value when built (a hostile value never exists as a command):
a mode not in ``COMMANDER_MODES``, N or K_s out of :data:`COMMAND_BOUNDS` raise
:class:`app.errors.InvalidInputError` naming the field, its symbol, its range and the value.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from app.checks import Bound, check_value
from app.errors import InvalidInputError, choices_message
from app.geometry.profile import CalibrationProfile
from app.gestures.config import COMMANDER_MODES

COMMAND_BOUNDS = {
    "frames_to_pick": Bound(1, 60, integer=True, symbol="N"),
    "scale": Bound(0.05, 20.0, finite=True, symbol="K_s"),
}
"""The numeric commands' ranges."""


@dataclass(frozen=True)
class EStop:
    """Latch the e-stop; ``by`` names who pressed it ("viewer #3"), which the page shows.
    Anyone may send it; nothing sent with it may release the robot."""

    by: str = "an operator"


@dataclass(frozen=True)
class ResetEStop:
    """Release the e-stop; the robot holds until Enable and a fresh arming gesture."""


@dataclass(frozen=True)
class SetEnabled:
    """The deadman: ``enabled`` True lets the robot follow (refused while latched)."""

    enabled: bool

    def __post_init__(self) -> None:
        if not isinstance(self.enabled, bool):
            raise InvalidInputError(f"command 'enable' must be true or false, "
                                    f"got {self.enabled!r}")


@dataclass(frozen=True)
class Home:
    """Drive the arm to its home pose (refused while latched)."""


@dataclass(frozen=True)
class SetMode:
    """The commander's mode: ``discrete`` (the paper's picks) or ``continuous`` (clutch)."""

    mode: str

    def __post_init__(self) -> None:
        if self.mode not in COMMANDER_MODES:
            raise InvalidInputError(choices_message("mode", self.mode, COMMANDER_MODES))


@dataclass(frozen=True)
class SetFramesToPick:
    """N, the still frames a discrete pick counts."""

    n: int

    def __post_init__(self) -> None:
        check_value("frames_to_pick", self.n, COMMAND_BOUNDS["frames_to_pick"],
                    InvalidInputError)


@dataclass(frozen=True)
class SetScale:
    """K_s, the H → W scale."""

    k_s: float

    def __post_init__(self) -> None:
        check_value("scale", self.k_s, COMMAND_BOUNDS["scale"], InvalidInputError)


MAX_SPEC_CHARS = 1000
"""Longest source spec a command carries [characters]."""


@dataclass(frozen=True)
class SwitchSource:
    """Feed the pipeline from ``spec`` (``camera:0``, ``browser``, ``demo``, a URL or a
    file: ``app.sources.VALID_FORMS``); the robot moves nothing on its own for it."""

    spec: str

    def __post_init__(self) -> None:
        if not isinstance(self.spec, str) or not self.spec.strip() \
                or len(self.spec) > MAX_SPEC_CHARS:
            raise InvalidInputError(f"command 'source' must be a source spec such as "
                                    f"'camera:0' or 'demo' (1 to {MAX_SPEC_CHARS} "
                                    f"characters), got {str(self.spec)[:80]!r}")


RECORD_ACTIONS = ("start", "stop", "discard")
"""What :class:`Record` may ask of the episode recorder."""


@dataclass(frozen=True)
class Record:
    """Start an episode of ``task`` (``start``), end and save it (``stop``) or end and
    remove it (``discard``); needs ``--dataset``."""

    action: str
    task: str = ""

    def __post_init__(self) -> None:
        if self.action not in RECORD_ACTIONS:
            raise InvalidInputError(choices_message("record action", self.action,
                                                    RECORD_ACTIONS))
        if not isinstance(self.task, str):
            raise InvalidInputError("'start' needs 'task', a sentence saying what you "
                                    "demonstrate")


@dataclass(frozen=True)
class SaveCalibration:
    """Write ``profile`` to ``path`` (crash-safe, the previous file kept as ``.bak``) and
    switch the running pipeline to it; the robot holds, Enable is kept (the wizard's Save)."""

    profile: CalibrationProfile
    path: Path

    def __post_init__(self) -> None:
        if not isinstance(self.profile, CalibrationProfile) or not isinstance(self.path, Path):
            raise InvalidInputError("a calibration save needs a CalibrationProfile and the "
                                    "Path to write it to")


@dataclass(frozen=True)
class TakeControl:
    """Ask for control (granted when nobody else holds it)."""


@dataclass(frozen=True)
class ReleaseControl:
    """Give back control the sender holds; the robot holds."""


OperatorCommand = (EStop | ResetEStop | SetEnabled | Home | SetMode | SetFramesToPick
                   | SetScale | SwitchSource | Record | SaveCalibration | TakeControl
                   | ReleaseControl)
"""Every command the session takes."""

ROBOT_ORDER: tuple[type, ...] = (EStop, ResetEStop, SetMode, SetFramesToPick, SetScale,
                                 SetEnabled, Home)
"""The order the commands of one request take effect in: stopping first, moving last."""

ALONE: tuple[type, ...] = (SwitchSource, Record, SaveCalibration, TakeControl, ReleaseControl)
"""The commands sent in a request of their own."""


@dataclass(frozen=True)
class PageViewer:
    """A viser viewer, by its client id (None: a viewer not known, e.g. a key press
    whose client is gone; it may only do what anyone may)."""

    client_id: int | None


@dataclass(frozen=True)
class HttpClient:
    """An HTTP client, by the control token it sent (None: none)."""

    token: str | None


Sender = PageViewer | HttpClient
"""Who sent a command."""
