"""``start | stop | discard`` with a task: the one place the page and the API turn a
request into a recorder call (the caller has checked that it comes from the controller)."""

from __future__ import annotations

from typing import Any

from app.errors import InvalidInputError, choices_message

ACTIONS = ("start", "stop", "discard")


def apply_record_command(recorder, body: Any) -> dict:
    """Run ``{"action": "start"|"stop"|"discard", "task": str}`` on ``recorder``; returns
    its status as JSON. Raises InvalidInputError naming what is wrong."""
    if recorder is None:
        raise InvalidInputError("recording is off: start the app with --dataset DIR")
    if not isinstance(body, dict):
        raise InvalidInputError('send a JSON object such as {"action": "start", '
                                '"task": "pick the red cube"}')
    unknown = set(body) - {"action", "task"}
    if unknown:
        raise InvalidInputError(f"unknown field(s) {sorted(unknown)}; valid: action, task")
    action = body.get("action")
    if action not in ACTIONS:
        raise InvalidInputError(choices_message("record action", action, ACTIONS))
    if action == "start":
        task = body.get("task")
        if not isinstance(task, str):
            raise InvalidInputError("'start' needs 'task', a sentence saying what you "
                                    "demonstrate")
        status = recorder.start(task)
    elif action == "stop":
        status = recorder.stop()
    else:
        status = recorder.discard()
    return status.to_json()
