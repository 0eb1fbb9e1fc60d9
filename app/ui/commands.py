"""The operator's commands, common to the page's controls and ``POST /api/command``."""

from __future__ import annotations

from typing import Any, Protocol

from app.checks import Bound, check_value
from app.errors import InvalidInputError, choices_message
from app.gestures.config import COMMANDER_MODES

COMMAND_KEYS = ("mode", "frames_to_pick", "scale", "enable", "estop", "reset", "home")
"""Keys a command may hold; several may be combined in one request."""

COMMAND_BOUNDS = {
    "frames_to_pick": Bound(1, 60, integer=True, symbol="N"),
    "scale": Bound(0.05, 20.0, finite=True, symbol="K_s"),
}
"""The numeric commands' ranges, checked before anything is changed."""


class TeleopControls(Protocol):
    """What the commands act on (implemented by :class:`app.teleop.operator.Teleop`)."""

    def set_mode(self, mode: str) -> None: ...

    def set_frames_to_pick(self, n: int) -> None: ...

    def set_scale(self, k_s: float) -> None: ...

    def set_enabled(self, enabled: bool) -> None: ...

    def estop(self) -> None: ...

    def reset(self) -> None: ...

    def home(self) -> None: ...

    def settings(self) -> dict[str, Any]: ...


def _flag(body: dict[str, Any], key: str) -> bool:
    value = body[key]
    if not isinstance(value, bool):
        raise InvalidInputError(f"command {key!r} must be true or false, got {value!r}")
    return value


def apply_command(controls: TeleopControls, body: object) -> dict[str, Any]:
    """Validate and apply one command; returns the settings afterwards.

    body: a JSON object such as ``{"mode": "continuous"}``, ``{"estop": true}``,
        ``{"frames_to_pick": 7}``, ``{"scale": 2.0}`` (K_s), ``{"enable": true}``,
        ``{"reset": true}``, ``{"home": true}``.
    Raises :class:`InvalidInputError` (nothing applied) for an unknown key or a bad value.
    With ``"estop": true`` the e-stop is applied and ``enable``, ``reset`` and ``home`` in
    the same body are ignored: the robot stays latched.
    """
    if not isinstance(body, dict) or not body:
        raise InvalidInputError("a command is a non-empty JSON object; valid keys: "
                                + ", ".join(COMMAND_KEYS))
    for key in body:
        if key not in COMMAND_KEYS:
            raise InvalidInputError(choices_message("command", key, COMMAND_KEYS))
    if "mode" in body and body["mode"] not in COMMANDER_MODES:
        raise InvalidInputError(choices_message("mode", body["mode"], COMMANDER_MODES))
    for key, bound in COMMAND_BOUNDS.items():
        if key in body:
            check_value(key, body[key], bound, InvalidInputError)
    flags = {key: _flag(body, key) for key in ("enable", "estop", "reset", "home") if key in body}

    if flags.get("estop"):
        # stopping wins: nothing in the same body may release or restart the robot
        controls.estop()
        flags = {key: value for key, value in flags.items() if key == "estop"}
        body = {key: value for key, value in body.items() if key not in ("enable", "reset",
                                                                          "home")}
    if flags.get("reset"):
        controls.reset()
    if "mode" in body:
        controls.set_mode(body["mode"])
    if "frames_to_pick" in body:
        controls.set_frames_to_pick(int(body["frames_to_pick"]))
    if "scale" in body:
        controls.set_scale(float(body["scale"]))
    if "enable" in body:
        controls.set_enabled(flags["enable"])
    if flags.get("home"):
        controls.home()
    return controls.settings()
