"""The safety bar: the top of every viewer's panel, always in the same place.

One bar per viewer (viser's per-client GUI, ``client.gui``), because what it shows
depends on who looks: a large E-STOP (also on the Space key while the page has focus), a
fixed-size state chip (LIVE / HOLD / DISABLED / E-STOP LATCHED), who is in control (and
who asks for it) and either Take control (Request control while another viewer holds
it) or Release control: two buttons, one shown at a time, so a press means what its label
said (a toggle pressed twice in quick succession gave control back and took it again).
Every row has a fixed height, so nothing above or inside the bar rewraps and E-STOP never
moves; :mod:`app.ui.page.bar_style` pins the rows on screen.

The bar shows the control arbiter's state; its E-STOP, Take and Release control go to
``TeleopSession.apply``. :class:`BarPanel` is the page's panel that builds each bar.
The rules of who may command live in :mod:`app.teleop.rules` and the arbiter, not here.
"""

from __future__ import annotations

import re
from collections.abc import Callable
from dataclasses import dataclass

import viser

from app.errors import NotInControlError
from app.seam.commands import EStop, PageViewer, ReleaseControl, TakeControl
from app.seam.snapshot import RobotView
from app.security.gate import ESTOP, RELEASE_CONTROL, TAKE_CONTROL
from app.security.page_text import html_text
from app.teleop.control_arbiter import Controller, ControlRequest
from app.teleop.session import TeleopSession
from app.ui.page.bar_style import CHIP_ROW_PX, CONTROL_ROW_PX, bar_stylesheet
from app.ui.page.panel import PageSnapshot

BAR_ORDER = -100.0
"""GUI order of the bar's first row: below every default order, so it is the panel's top."""
ENABLE_ORDER = BAR_ORDER + 2.5
"""GUI order of the viewer's Enable (deadman), built by ``app.ui.page.controls_panel``: in the
bar, under the control line, so E-STOP, Enable and Take control are on screen together."""

_ESTOP_ICON = viser.Icon.ALERT_OCTAGON_FILLED
"""The E-STOP's icon: the only button with it (``app.ui.page.bar_style`` selects it)."""

_CHIP_COLOURS = {"LIVE": ("#1b7f3b", "#ffffff"), "HOLD": ("#b7791f", "#ffffff"),
                 "DISABLED": ("#5f6670", "#ffffff"), "E-STOP LATCHED": ("#c81e1e", "#ffffff")}


@dataclass(frozen=True)
class BarState:
    """What one viewer's bar shows.

    chip: LIVE, HOLD, DISABLED or E-STOP LATCHED; detail: why, in words.
    control: the control line ("You are in control", "Viewing — viewer #2 has control"…).
    in_control: this viewer holds control; can_take: control is free for this viewer
        (else someone else holds it and this viewer may only request it).
    """

    chip: str
    detail: str
    control: str
    in_control: bool
    can_take: bool


def bar_state(robot: RobotView, holder: Controller | None, client_id: int,
              request: ControlRequest | None = None) -> BarState:
    """The bar of viewer ``client_id`` for the robot ``robot``, controller ``holder`` and
    the pending request for control ``request``."""
    if robot.estop:
        reason = (robot.reason or "e-stop").removeprefix("e-stop ")
        reason = re.sub(rf"\bviewer #{client_id}\b", "you", reason)
        chip, detail = "E-STOP LATCHED", f"{reason} · Reset e-stop to clear"
    elif not robot.enabled:
        chip, detail = "DISABLED", "deadman off: tick Enable to move"
    elif robot.holding:
        chip, detail = "HOLD", robot.reason or "holding still"
    else:
        chip, detail = "LIVE", "the robot follows the hand"
    mine = holder is not None and holder.is_viewer(client_id)
    if mine:
        control = "You are in control"
        if request is not None:
            control += f" · viewer #{request.client_id} asks for it"
    elif holder is None:
        control = "Nobody in control: press Take control to command"
    else:
        control = f"Viewing — {holder.label} has control"
        if request is not None and request.client_id == client_id:
            control += " · you asked for it"
    return BarState(chip, detail, control, mine, holder is None)


def chip_html(state: BarState) -> str:
    """The chip and its detail as one fixed-height row of HTML (the detail wraps onto at
    most two lines: the texts above are short enough for them at 1280x720 and on a
    phone)."""
    bg, fg = _CHIP_COLOURS[state.chip]
    return (
        '<div data-testid="hf-chip-row" style="display:flex;align-items:center;gap:8px;'
        f'height:{CHIP_ROW_PX}px;padding:0 12px;overflow:hidden;">'
        f'<span data-testid="hf-chip" style="flex:0 0 124px;width:124px;height:28px;'
        f'line-height:28px;text-align:center;border-radius:6px;font-weight:700;white-space:nowrap;'
        f'font-size:13px;background:{bg};color:{fg};">{html_text(state.chip)}</span>'
        f'<span data-testid="hf-chip-detail" title="{html_text(state.detail)}" '
        'style="flex:1 1 0;min-width:0;max-height:30px;overflow:hidden;font-size:12px;'
        f'line-height:15px;">{html_text(state.detail)}</span></div>')


def control_html(state: BarState) -> str:
    """The control line as one fixed-height row of HTML (at most two lines)."""
    weight = 700 if state.in_control else 400
    return (f'<div data-testid="hf-control" title="{html_text(state.control)}" '
            f'style="height:{CONTROL_ROW_PX}px;display:flex;align-items:center;padding:0 12px;'
            f'overflow:hidden;font-size:13px;line-height:16px;font-weight:{weight};">'
            f'{html_text(state.control)}</div>')


class SafetyBar:
    """One viewer's safety bar, built at the top of its panel.

    client: the viewer.
    session: what its presses go to (``TeleopSession.apply``) and who holds control.
    """

    def __init__(self, client: viser.ClientHandle, session: TeleopSession) -> None:
        self.client_id = client.client_id
        self._session = session
        self._arbiter = session.arbiter
        self._sender = PageViewer(client.client_id)
        gui = client.gui
        self.style = gui.add_html(bar_stylesheet(), order=BAR_ORDER - 1)
        self.estop_button = gui.add_button(
            "E-STOP", color="red", icon=_ESTOP_ICON, order=BAR_ORDER,
            hint="Stops the robot at once and latches until Reset e-stop; anyone may press it")
        self.chip = gui.add_html("", order=BAR_ORDER + 1)
        self.control = gui.add_html("", order=BAR_ORDER + 2)
        self.take = gui.add_button("Take control", icon=viser.Icon.HAND_STOP,
                                   order=BAR_ORDER + 3,
                                   hint="One viewer commands the robot at a time; while "
                                        "another holds control, this asks them for it")
        self.release = gui.add_button("Release control", icon=viser.Icon.HAND_STOP,
                                      order=BAR_ORDER + 3, visible=False,
                                      hint="Give control back; the robot holds")
        self.hotkey = gui.add_command("E-STOP", description="stop the robot now",
                                      hotkey="space", icon=viser.Icon.ALERT_OCTAGON)
        self.estop_button.on_click(lambda _e: self._press())
        self.hotkey.on_trigger(lambda _e: self._press())
        self.take.on_click(lambda _e: self._take())
        self.release.on_click(lambda _e: self._release())
        self._shown: BarState | None = None

    def _press(self) -> None:
        self._session.apply(EStop(f"viewer #{self.client_id}"), self._sender)

    def _take(self) -> None:
        """Take control, or ask for it while someone else holds it. Never a toggle: a
        second press that arrives after the label changed does not undo the first."""
        try:
            self._session.apply(TakeControl(), self._sender)
        except NotInControlError:
            self._arbiter.request_viewer(self.client_id)

    def _release(self) -> None:
        self._session.apply(ReleaseControl(), self._sender)

    def refresh(self, page: PageSnapshot) -> None:
        """Show the tick's robot and the arbiter's controller."""
        self.show(page.snap.robot)

    def show(self, robot: RobotView) -> BarState:
        """Show ``robot`` and the arbiter's controller; sends only what changed."""
        state = bar_state(robot, self._arbiter.holder, self.client_id, self._arbiter.request)
        old = self._shown
        if old is None or (old.chip, old.detail) != (state.chip, state.detail):
            self.chip.content = chip_html(state)
        if old is None or (old.control, old.in_control) != (state.control, state.in_control):
            self.control.content = control_html(state)
        if old is None or (old.in_control, old.can_take) != (state.in_control, state.can_take):
            self.take.label = "Take control" if state.can_take else "Request control"
            self.take.visible = not state.in_control
            self.release.visible = state.in_control
        self._shown = state
        return state


class BarPanel:
    """The page's panel of safety bars: one :class:`SafetyBar` per viewer.

    session: what the bars' presses go to.
    let: ``let(handle, action)`` of the control gate (``app.security.viser_gate``): each
        bar's E-STOP, Space key, Take and Release control are let through for anyone.
    """

    def __init__(self, session: TeleopSession, let: Callable[[object, str], None]) -> None:
        self._session = session
        self._let = let

    def build(self, client: viser.ClientHandle) -> SafetyBar:
        """Viewer ``client``'s bar, at the top of its panel."""
        bar = SafetyBar(client, self._session)
        for handle, action in ((bar.estop_button, ESTOP), (bar.hotkey, ESTOP),
                               (bar.take, TAKE_CONTROL), (bar.release, RELEASE_CONTROL)):
            self._let(handle, action)
        return bar

    def refresh(self, page: PageSnapshot) -> None:
        """Nothing shared: each bar follows the tick."""
