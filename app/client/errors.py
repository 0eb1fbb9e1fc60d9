"""What can go wrong talking to a Hands-Free server, one class per cause.

Every error is a :class:`app.errors.HandsFreeError`; ``status`` is the HTTP status (0 when
no answer came) and the message is the server's own reason, with what to do.
"""

from __future__ import annotations

from app.errors import HandsFreeError


class ClientError(HandsFreeError):
    """A request to the server failed; ``status`` its HTTP status (0: no answer)."""

    def __init__(self, message: str, status: int = 0) -> None:
        super().__init__(message)
        self.status = status


class ServerUnreachableError(ClientError):
    """No answer: the app is not running at that URL, or the network is down."""


class BadRequestError(ClientError):
    """400: the server refused a value (an unknown command, a number out of range…)."""


class ForbiddenError(ClientError):
    """403: refused before any handler (a missing launch key, a host not allowed)."""


class NotInControlError(ForbiddenError):
    """403: the request needs control and this client does not hold it."""


class ControlLostError(NotInControlError):
    """This client held control and lost it; ``reason`` says why (its lease ran out,
    it was released)."""

    def __init__(self, reason: str, status: int = 403) -> None:
        super().__init__(f"control lost: {reason}; take control again "
                         "(HandsFree.take_control())", status)
        self.reason = reason


class ConflictError(ClientError):
    """409: the request clashes with the app's state."""


class ControlHeldError(ConflictError):
    """409: someone else (a viewer, another script) holds control."""


class EStopLatchedError(ConflictError):
    """409: the e-stop is latched; ``reset()`` it, then enable."""


class RecordingError(ConflictError):
    """409: the recorder refused (no dataset, an episode already running, none to stop)."""


class FrameRejectedError(ClientError):
    """A pushed frame was refused: 409 the app reads no pushed frames (not ``--source
    browser``), 413 too large, 415 not sent as a JPEG, 422 undecodable."""
