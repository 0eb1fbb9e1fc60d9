"""``start | stop | discard`` with a task: the one place a :class:`~app.seam.commands.Record`
command (from the page or ``POST /api/record``, through ``TeleopSession.apply``, which has
checked that it comes from the controller) becomes a recorder call."""

from __future__ import annotations

from typing import Any

from app.errors import InvalidInputError, choices_message
from app.seam.commands import RECORD_ACTIONS, Record


def record_from_json(body: Any) -> Record:
    """``{"action": "start"|"stop"|"discard", "task": str}`` as a :class:`Record`; raises
    InvalidInputError naming what is wrong."""
    if not isinstance(body, dict):
        raise InvalidInputError('send a JSON object such as {"action": "start", '
                                '"task": "pick the red cube"}')
    unknown = set(body) - {"action", "task"}
    if unknown:
        raise InvalidInputError(f"unknown field(s) {sorted(unknown)}; valid: action, task")
    action = body.get("action")
    if action == "start" and not isinstance(body.get("task"), str):
        raise InvalidInputError("'start' needs 'task', a sentence saying what you "
                                "demonstrate")
    if not isinstance(action, str) or action not in RECORD_ACTIONS:
        raise InvalidInputError(choices_message("record action", action, RECORD_ACTIONS))
    return Record(action, body.get("task", "") if action == "start" else "")


def apply_record(recorder, command: Record) -> dict:
    """Run ``command`` on ``recorder``; returns its status as JSON. Raises
    InvalidInputError when recording is off."""
    if recorder is None:
        raise InvalidInputError("recording is off: start the app with --dataset DIR")
    if command.action == "start":
        status = recorder.start(command.task)
    elif command.action == "stop":
        status = recorder.stop()
    else:
        status = recorder.discard()
    return status.to_json()
