"""The operator's commands as JSON (the page's controls and ``POST /api/command``) → the
typed commands of :mod:`app.seam.commands`, which ``TeleopSession.apply`` takes."""

from __future__ import annotations

from typing import Any

from app.errors import InvalidInputError, choices_message
from app.seam.commands import (
    COMMAND_BOUNDS,
    EStop,
    Home,
    OperatorCommand,
    ResetEStop,
    SetEnabled,
    SetFramesToPick,
    SetMode,
    SetScale,
)

COMMAND_KEYS = ("mode", "frames_to_pick", "scale", "enable", "estop", "reset", "home")
"""Keys a command may hold; several may be combined in one request."""

__all__ = ["COMMAND_BOUNDS", "COMMAND_KEYS", "commands_from_json"]


def _flag(body: dict[str, Any], key: str) -> bool:
    value = body[key]
    if not isinstance(value, bool):
        raise InvalidInputError(f"command {key!r} must be true or false, got {value!r}")
    return value


def commands_from_json(body: object) -> tuple[OperatorCommand, ...]:
    """The commands of one JSON object such as ``{"mode": "continuous"}``,
    ``{"estop": true}``, ``{"frames_to_pick": 7}``, ``{"scale": 2.0}`` (K_s),
    ``{"enable": true}``, ``{"reset": true}``, ``{"home": true}``, combinable.

    Every key and value is checked before any command is returned: an unknown key or a bad
    value raises :class:`InvalidInputError` naming it. ``"estop": false`` (and ``reset`` /
    ``home`` false) ask for nothing.
    """
    if not isinstance(body, dict) or not body:
        raise InvalidInputError("a command is a non-empty JSON object; valid keys: "
                                + ", ".join(COMMAND_KEYS))
    for key in body:
        if key not in COMMAND_KEYS:
            raise InvalidInputError(choices_message("command", key, COMMAND_KEYS))
    commands: list[OperatorCommand] = []
    if "mode" in body:
        commands.append(SetMode(body["mode"]))
    if "frames_to_pick" in body:
        commands.append(SetFramesToPick(body["frames_to_pick"]))
    if "scale" in body:
        commands.append(SetScale(body["scale"]))
    flags = {key: _flag(body, key) for key in ("enable", "estop", "reset", "home") if key in body}
    if flags.get("estop"):
        commands.append(EStop())
    if flags.get("reset"):
        commands.append(ResetEStop())
    if "enable" in flags:
        commands.append(SetEnabled(flags["enable"]))
    if flags.get("home"):
        commands.append(Home())
    return tuple(commands)
