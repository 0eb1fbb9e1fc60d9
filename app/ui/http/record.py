"""``/api/record``: ``GET`` the recording status (anyone), ``POST`` ``{"action":
"start"|"stop"|"discard", "task": ...}`` as ``application/json`` (the controller's token
only): a :class:`~app.seam.commands.Record` through ``TeleopSession.apply``, whose rules
decide, as for ``/api/command``.

The route's answers, as (HTTP status, JSON body); ``app.ui.http.server`` serves them.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import TYPE_CHECKING, Any

from app.errors import HandsFreeError, InvalidInputError, NotInControlError
from app.record.commands import record_from_json
from app.seam.commands import HttpClient

if TYPE_CHECKING:
    from app.record.recorder import Recorder
    from app.teleop.session import TeleopSession

Reply = tuple[int, dict[str, Any]]
"""An HTTP status and the JSON body to answer with."""

NEEDS_TOKEN = ("recording needs the controller's token (POST /api/control, then "
               "'Authorization: Bearer TOKEN')")


def record_status(recorder: Recorder | None) -> Reply:
    """``GET /api/record``: whether recording is on and, if so, the episode's status."""
    if recorder is None:
        return 200, {"enabled": False}
    return 200, {"enabled": True, **recorder.status.to_json()}


def record_request(session: TeleopSession, sender: HttpClient,
                   read_body: Callable[[], Any]) -> Reply:
    """``POST /api/record`` from ``sender``: refused before its body is read unless it
    holds control; ``read_body`` gives the request's JSON (the handler's
    ``json_body``, which answers a malformed body 400 itself)."""
    if not session.rules.may(sender):
        return 403, {"error": NEEDS_TOKEN}
    try:
        status = session.apply(record_from_json(read_body()), sender)
    except NotInControlError:
        return 403, {"error": NEEDS_TOKEN}
    except InvalidInputError as exc:
        return 400, {"error": str(exc)}
    except HandsFreeError as exc:
        return 409, {"error": str(exc)}
    return 200, {"ok": True, **status}
