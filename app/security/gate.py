"""The one rule of who may do what: only the client holding control acts.

Every page event (through :mod:`app.security.viser_gate`) and every HTTP command (through
the API's handler) asks :class:`ControlGate`. Anyone may stop the robot, ask for
control (and give back control they hold) and change their own view; every other effect — robot, settings, source,
calibration wizard, profiles — needs control. The page's look (issue 13) asks the same
gate, e.g. to draw controls as disabled for a viewer.
"""

from __future__ import annotations

from typing import Protocol


class Arbiter(Protocol):
    """What the gate asks :class:`app.teleop.control_arbiter.ControlArbiter`."""

    def is_viewer_controller(self, client_id: int | None) -> bool: ...

    def check_token(self, token: str | None) -> bool: ...


ESTOP = "estop"
TAKE_CONTROL = "take_control"
RELEASE_CONTROL = "release_control"
VIEW = "view"
COMMAND = "command"
"""Actions: the e-stop, taking and giving back control, changing what the sender alone
sees (its own overlay switches), and any other command."""
ANYONE = frozenset({ESTOP, TAKE_CONTROL, RELEASE_CONTROL, VIEW})
"""What a client without control may do."""


def action_of(body: object) -> str:
    """The action of an ``/api/command`` body: a bare ``{"estop": true}`` is the e-stop,
    anything else a command."""
    bare_estop = isinstance(body, dict) and list(body) == ["estop"] and body["estop"] is True
    return ESTOP if bare_estop else COMMAND


class ControlGate:
    """arbiter: who holds control."""

    def __init__(self, arbiter: Arbiter) -> None:
        self.arbiter = arbiter

    def viewer_may(self, client_id: int | None, action: str = COMMAND) -> bool:
        """May viser viewer ``client_id`` do ``action``?"""
        return action in ANYONE or self.arbiter.is_viewer_controller(client_id)

    def http_may(self, token: str | None, action: str = COMMAND) -> bool:
        """May the HTTP client with ``token`` (None: none) do ``action``? A controller's
        token also refreshes its lease."""
        return action in ANYONE or self.arbiter.check_token(token)
