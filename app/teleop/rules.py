"""Who may do what, and in which order: the one home of the operator commands' rules.

Every command of the page, the HTTP API and the keyboard reaches the robot through
:meth:`CommandRules.apply` (``TeleopSession.apply``):

- **Who.** Anyone may :class:`EStop`, ask for control (:class:`TakeControl`, granted when
  nobody holds it) and give back control they hold; every other command needs control
  (:class:`app.security.gate.ControlGate` over the session's :class:`ControlArbiter`),
  else :class:`app.errors.NotInControlError` and nothing changes.
- **Stopping wins.** In one request the e-stop takes effect first; :class:`ResetEStop`,
  :class:`SetEnabled` and :class:`Home` sent with it are dropped, so the robot stays
  latched. The others follow in :data:`app.seam.commands.ROBOT_ORDER` (reset, mode, N,
  K_s, Enable, Home: moving last).
- **Latched.** While the e-stop is latched, Enable on and Home are refused ("reset it
  first"); Reset leaves the deadman off, so the robot holds until Enable and a fresh
  arming gesture (:class:`app.teleop.operator.Teleop`).
- **Alone.** :class:`SwitchSource`, :class:`Record` and :class:`SaveCalibration` (like
  taking and giving back control) come in a request of their own; they need control, and
  none is refused while latched or with the deadman off (they move nothing; a new profile
  makes the robot hold).
- **Losing control** drops the deadman (``TeleopSession.control_lost``).

No viser or tornado here: the safety table (``tests/teleop/test_safety_table.py``) runs it
headless.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any, Protocol

from app.errors import EStopLatchedError, InvalidInputError, NotInControlError
from app.seam.commands import (
    ALONE,
    ROBOT_ORDER,
    EStop,
    Home,
    HttpClient,
    OperatorCommand,
    PageViewer,
    Record,
    ReleaseControl,
    ResetEStop,
    SaveCalibration,
    Sender,
    SetEnabled,
    SetFramesToPick,
    SetMode,
    SetScale,
    SwitchSource,
    TakeControl,
)
from app.security.gate import COMMAND, ESTOP, RELEASE_CONTROL, TAKE_CONTROL, ControlGate
from app.teleop.control_arbiter import ControlArbiter

NEEDS_CONTROL = ("only the viewer or client holding control can do that: take control "
                 "first (the page's 'Take control', or POST /api/control for its token)")


class TeleopControls(Protocol):
    """What the commands act on (implemented by :class:`app.teleop.operator.Teleop`)."""

    def set_mode(self, mode: str) -> None: ...

    def set_frames_to_pick(self, n: int) -> None: ...

    def set_scale(self, k_s: float) -> None: ...

    def set_enabled(self, enabled: bool) -> None: ...

    def estop(self, by: str = "an operator") -> None: ...

    def reset(self) -> None: ...

    def home(self) -> None: ...

    def settings(self) -> dict[str, Any]: ...


class SessionActions(Protocol):
    """What the session does for the commands beside the robot's (implemented by
    :class:`app.teleop.session.TeleopSession`)."""

    def switch_source(self, spec: str) -> object: ...

    def record(self, command: Record) -> dict[str, Any]: ...

    def save_profile(self, command: SaveCalibration) -> None: ...


def action_of(commands: Sequence[OperatorCommand]) -> str:
    """The gate's action for one request: the e-stop when it holds e-stops only, taking or
    giving back control when it is that alone, else a command (which needs control)."""
    if commands and all(isinstance(c, EStop) for c in commands):
        return ESTOP
    if len(commands) == 1 and isinstance(commands[0], TakeControl):
        return TAKE_CONTROL
    if len(commands) == 1 and isinstance(commands[0], ReleaseControl):
        return RELEASE_CONTROL
    return COMMAND


def in_order(commands: Sequence[OperatorCommand]) -> list[OperatorCommand]:
    """The robot commands of one request in the order they take effect (stopping wins)."""
    alone = [c for c in commands if isinstance(c, ALONE)]
    if alone:
        names = {TakeControl: "take or release control", ReleaseControl:
                 "take or release control", SwitchSource: "switch the source",
                 Record: "record", SaveCalibration: "save a calibration"}
        raise InvalidInputError(f"{names[type(alone[0])]} in a request of its own")
    if any(isinstance(c, EStop) for c in commands):
        commands = [c for c in commands if not isinstance(c, (ResetEStop, SetEnabled, Home))]
    return sorted(commands, key=lambda c: ROBOT_ORDER.index(type(c)))


def apply_to(controls: TeleopControls, commands: Sequence[OperatorCommand]) -> dict[str, Any]:
    """Apply robot commands in order, without asking who sent them (the caller has);
    returns the settings afterwards. Enable on and Home are refused while latched."""
    for command in in_order(commands):
        latched = bool(controls.settings()["estop"])
        if isinstance(command, EStop):
            controls.estop(command.by)
        elif isinstance(command, ResetEStop):
            controls.reset()
        elif isinstance(command, SetMode):
            controls.set_mode(command.mode)
        elif isinstance(command, SetFramesToPick):
            controls.set_frames_to_pick(int(command.n))
        elif isinstance(command, SetScale):
            controls.set_scale(float(command.k_s))
        elif isinstance(command, SetEnabled):
            if command.enabled and latched:
                raise EStopLatchedError("the e-stop is latched: reset it first, then enable")
            controls.set_enabled(command.enabled)
        elif isinstance(command, Home):
            if latched:
                raise EStopLatchedError("the e-stop is latched: reset it first, then home")
            controls.home()
    return controls.settings()


class CommandRules:
    """The rules over one session's controls and its arbiter.

    controls: what robot commands act on; arbiter: who holds control;
    session: what switches the source and records (None: those commands are refused).
    """

    def __init__(self, controls: TeleopControls, arbiter: ControlArbiter,
                 session: SessionActions | None = None) -> None:
        self.controls = controls
        self.arbiter = arbiter
        self._session = session
        self.gate = ControlGate(arbiter)
        """Asked by every page event (``app.security.viser_gate``) and HTTP route."""

    def may(self, sender: Sender, action: str = COMMAND) -> bool:
        """Whether ``sender`` may do ``action`` now (an HTTP controller's lease is
        refreshed by asking)."""
        if isinstance(sender, PageViewer):
            return self.gate.viewer_may(sender.client_id, action)
        return self.gate.http_may(sender.token, action)

    def apply(self, commands: OperatorCommand | Sequence[OperatorCommand],
              sender: Sender) -> dict[str, Any]:
        """Check who sent ``commands``, then apply them in order; returns the settings
        (for :class:`Record`: the recorder's status).

        Raises :class:`NotInControlError` (nothing applied) when ``sender`` may not, and
        :class:`InvalidInputError` for a command refused by the state (latched, …).
        """
        batch = tuple(commands) if isinstance(commands, (tuple, list)) else (commands,)
        action = action_of(batch)
        if not self.may(sender, action):
            raise NotInControlError(NEEDS_CONTROL)
        if action == TAKE_CONTROL:
            self._take(sender)
        elif action == RELEASE_CONTROL:
            self._release(sender)
        elif len(batch) == 1 and isinstance(batch[0], (SwitchSource, Record, SaveCalibration)):
            return self._session_command(batch[0])
        else:
            return apply_to(self.controls, batch)
        return self.controls.settings()

    def _session_command(self, command: SwitchSource | Record | SaveCalibration
                         ) -> dict[str, Any]:
        if self._session is None:
            raise InvalidInputError("this session cannot switch sources, record or save a "
                                    "calibration")
        if isinstance(command, Record):
            return self._session.record(command)
        if isinstance(command, SaveCalibration):
            self._session.save_profile(command)
        else:
            self._session.switch_source(command.spec)
        return self.controls.settings()

    def settings(self) -> dict[str, Any]:
        """The settings in force (mode, N, K_s, deadman, e-stop)."""
        return self.controls.settings()

    def _take(self, sender: Sender) -> None:
        if isinstance(sender, HttpClient):
            raise InvalidInputError("an HTTP client takes control with POST /api/control, "
                                    "which returns its token")
        if sender.client_id is None or not self.arbiter.take_viewer(sender.client_id):
            holder = self.arbiter.holder
            raise NotInControlError(f"control is held by {holder.label if holder else '?'};"
                                    " you can view only")

    def _release(self, sender: Sender) -> None:
        if isinstance(sender, HttpClient):
            if not self.arbiter.release_token(sender.token):
                raise NotInControlError("this token does not hold control")
        elif sender.client_id is not None:
            self.arbiter.release_viewer(sender.client_id,
                                        f"viewer #{sender.client_id} let go")
