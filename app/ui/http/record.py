"""``/api/record``: ``GET`` the recording status (anyone), ``POST`` ``{"action":
"start"|"stop"|"discard", "task": ...}`` as ``application/json`` (the controller's token
only: :class:`app.security.gate.ControlGate` decides, as for ``/api/command``).

The route's answers, as (HTTP status, JSON body); ``app.ui.http.server`` serves them.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import TYPE_CHECKING, Any

from app.errors import HandsFreeError, InvalidInputError
from app.record.commands import apply_record_command

if TYPE_CHECKING:
    from app.record.recorder import Recorder

Reply = tuple[int, dict[str, Any]]
"""An HTTP status and the JSON body to answer with."""


def record_status(recorder: Recorder | None) -> Reply:
    """``GET /api/record``: whether recording is on and, if so, the episode's status."""
    if recorder is None:
        return 200, {"enabled": False}
    return 200, {"enabled": True, **recorder.status.to_json()}


def record_request(recorder: Recorder | None, may: bool, read_body: Callable[[], Any]) -> Reply:
    """``POST /api/record``: ``may`` is the control gate's verdict on the sender;
    ``read_body`` parses the request's JSON (raising :class:`InvalidInputError`)."""
    if not may:
        return 403, {"error": "recording needs the controller's token (POST /api/control, "
                              "then 'Authorization: Bearer TOKEN')"}
    try:
        status = apply_record_command(recorder, read_body())
    except InvalidInputError as exc:
        return 400, {"error": str(exc)}
    except HandsFreeError as exc:
        return 409, {"error": str(exc)}
    return 200, {"ok": True, **status}
