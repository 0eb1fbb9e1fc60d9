"""The single exception hierarchy of Hands-Free.

Every error a user can meet derives from :class:`HandsFreeError`. Messages say what was
wrong and what to do about it; where a value must be one of a set, the message lists the
valid choices.
"""

from __future__ import annotations

from collections.abc import Iterable


class HandsFreeError(Exception):
    """Base class of every error raised by Hands-Free on purpose."""


class InvalidInputError(HandsFreeError, ValueError):
    """An argument (an image, an array, a setting) has the wrong type, shape or value."""


class EStopLatchedError(InvalidInputError):
    """A command that would move the robot (Enable) while the e-stop is latched."""


class ConfigError(HandsFreeError, ValueError):
    """A setting or command-line option is invalid."""


class ModelError(HandsFreeError):
    """A neural-network model could not be obtained, verified or converted."""


class WeightsUnavailableError(ModelError):
    """The model weights are not cached and cannot be downloaded."""


class UnsupportedOpError(ModelError):
    """A TFLite graph uses an operator the converter does not implement."""


class CalibrationError(HandsFreeError):
    """A calibration step failed (no board found, too few views, degenerate points…)."""


class ProfileError(HandsFreeError):
    """A calibration profile file is missing, corrupt or fails validation."""


class RobotError(HandsFreeError):
    """The robot description, the IK or a robot bridge failed."""


class SafetyError(RobotError):
    """A command was refused by the safety stage (e-stop latched, invalid target…)."""


class SourceError(HandsFreeError):
    """A frame source could not be opened or stopped delivering frames."""


class NotInControlError(HandsFreeError, PermissionError):
    """A command that needs control came from a viewer or client that does not hold it."""


class RecordingError(HandsFreeError):
    """An episode cannot be recorded now (e.g. the dataset's disk is full)."""


def choices_message(what: str, value: object, valid: Iterable[object]) -> str:
    """Format "unknown <what> 'value'; valid choices: a, b, c"."""
    listed = ", ".join(repr(v) if not isinstance(v, str) else v for v in valid)
    return f"unknown {what} {value!r}; valid choices: {listed}"
