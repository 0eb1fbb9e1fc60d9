"""The calibration wizard drawn disabled for a viewer without control.

The wizard is one set of widgets on the shared GUI (``server.gui``), the same for every
viewer, so it cannot be disabled for one viewer alone. Each viewer instead gets its own
element placed first in the Calibration tab (viser's per-client GUI inside the server's
tab container), shown only while that viewer does not hold control: a line saying so and
a style that dims the tab's other widgets and makes them ignore the pointer.

viser (1.1.x) renders a container's children as sibling elements, each HTML element in
a ``<div>`` of its own, so the style selects *the siblings after the div holding our
marked element* (``:has()`` and ``~``) and names none of viser's or Mantine's classes.
The line is the pointer's target over the dimmed widgets (``cursor: not-allowed``);
their contents ignore it, so a click reaches no handler and sends nothing. The wizard's
drag gizmo in the 3-D view is hidden from such a viewer the same way viser lets one
viewer's scene differ: a hidden node of that viewer's own with the gizmo's name. This is
the look only: the keyboard can still reach a widget, and
:class:`app.security.viser_gate.ViserGate` refuses whatever such a viewer sends.
"""

from __future__ import annotations

import viser

from app.security.page_text import html_text
from app.teleop.control_arbiter import ControlArbiter, Controller
from app.ui.page.panel import PageSnapshot

VEIL_TESTID = "hf-view-only"
VEIL_ORDER = -1000.0
"""GUI order of the element: before the wizard and anything else in the tab."""

_SCOPE = f'div:has(> [data-testid="{VEIL_TESTID}"])'
VEIL_STYLE = (
    "<style>"
    f"{_SCOPE} ~ * {{opacity: 0.45; cursor: not-allowed; user-select: none;}}"
    f"{_SCOPE} ~ * * {{pointer-events: none !important;}}"
    "</style>")
"""Dims the widgets after the element and keeps the pointer from every one of them."""


def veil_text(holder: Controller | None, client_id: int) -> str | None:
    """What viewer ``client_id`` reads above the wizard while ``holder`` holds control
    (None: nobody), or None when that viewer holds it (no veil)."""
    if holder is not None and holder.is_viewer(client_id):
        return None
    if holder is None:
        return "Take control to calibrate."
    return f"View only — {holder.label} has control. Take control to calibrate."


def veil_html(text: str) -> str:
    """The element's content: the line, then the style that disables what follows."""
    return (f'<div data-testid="{VEIL_TESTID}" role="status" style="padding:6px 12px;'
            'margin:0 9px 6px;border-radius:6px;background:#5f6670;color:#ffffff;'
            f'font-size:13px;font-weight:600;">{html_text(text)}</div>{VEIL_STYLE}')


class ViewOnlyVeil:
    """One viewer's veil over the wizard, built in the current GUI container (the
    Calibration tab).

    client: the viewer; arbiter: who holds control.
    scene_controls: names of the wizard's scene nodes that are controls (the tool's drag
        gizmo in step 3): while veiled, this viewer's scene holds a hidden node of the
        same name, which viser draws for this viewer instead of the shared one.
    """

    def __init__(self, client: viser.ClientHandle, arbiter: ControlArbiter,
                 scene_controls: tuple[str, ...] = ()) -> None:
        self.client_id = client.client_id
        self._client = client
        self._arbiter = arbiter
        self._scene_controls = scene_controls
        self._hiding: list[viser.FrameHandle] = []
        self._shown: str | None = None
        text = veil_text(arbiter.holder, self.client_id)
        self.element = client.gui.add_html(veil_html(text or ""), order=VEIL_ORDER,
                                           visible=text is not None)
        self._hide_scene_controls(text is not None)
        self._shown = text

    def _hide_scene_controls(self, hide: bool) -> None:
        if hide and not self._hiding:
            self._hiding = [self._client.scene.add_frame(name, show_axes=False, visible=False)
                            for name in self._scene_controls]
        elif not hide:
            for node in self._hiding:
                node.remove()
            self._hiding = []

    def refresh(self, page: PageSnapshot) -> None:
        """Follow the arbiter: shown with its line while this viewer lacks control
        (sends only a change)."""
        text = veil_text(self._arbiter.holder, self.client_id)
        if text == self._shown:
            return
        if text is not None:
            self.element.content = veil_html(text)
        self.element.visible = text is not None
        self._hide_scene_controls(text is not None)
        self._shown = text


class VeilPanel:
    """The page's panel of veils: one :class:`ViewOnlyVeil` per viewer, first in ``tab``
    (the Calibration tab); ``arbiter`` and ``scene_controls`` as there."""

    def __init__(self, tab: viser.GuiTabHandle, arbiter: ControlArbiter,
                 scene_controls: tuple[str, ...]) -> None:
        self._tab = tab
        self._arbiter = arbiter
        self._scene_controls = scene_controls

    def build(self, client: viser.ClientHandle) -> ViewOnlyVeil:
        """Viewer ``client``'s veil over the wizard."""
        with self._tab:
            return ViewOnlyVeil(client, self._arbiter, self._scene_controls)

    def refresh(self, page: PageSnapshot) -> None:
        """Nothing shared: each veil follows the arbiter."""
