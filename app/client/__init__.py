"""A Python client of the Hands-Free HTTP API: ``from app.client import HandsFree``."""

from app.client.errors import (
    BadRequestError,
    ClientError,
    ConflictError,
    ControlHeldError,
    ControlLostError,
    EStopLatchedError,
    ForbiddenError,
    FrameRejectedError,
    NotInControlError,
    RecordingError,
    ServerUnreachableError,
)
from app.client.handsfree import DEFAULT_URL, HandsFree
from app.client.results import FrameResult, RecordStatus, RobotState, Settings, State

__all__ = [
    "DEFAULT_URL", "BadRequestError", "ClientError", "ConflictError", "ControlHeldError",
    "ControlLostError", "EStopLatchedError", "ForbiddenError", "FrameRejectedError",
    "FrameResult", "HandsFree", "NotInControlError", "RecordStatus", "RecordingError",
    "RobotState", "ServerUnreachableError", "Settings", "State",
]
