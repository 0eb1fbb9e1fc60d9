"""The stylesheet that keeps each viewer's safety bar on screen.

viser renders every GUI element of the panel as a sibling inside one scrolling area
(a Mantine ScrollArea; on a phone, the bottom sheet), so the bar's rows scroll away with
the tabs below them unless each row sticks to the top of that area. Each row is pinned
(``position: sticky``) at a fixed offset: the rows have fixed heights (``ROWS``), so the
offsets are known here and nothing in the bar rewraps. Two more rules keep the bar
reachable:

- viser unmounts a minimized panel's contents (the bar with them), so the main panel's
  minimize control is hidden and its header no longer toggles it (the panel stays put);
  on a phone the sheet's handle, which folds it, takes no taps, and the sheet takes the
  phone's full width;
- viser's orange "Software WebGL rendering detected" toast, which stays until closed, is
  not shown: it covered part of the 3-D view;
- the Mantine ancestors that clip with ``overflow: hidden`` would each become the rows'
  sticky container; ``overflow: clip`` clips the same without being one.

The selectors name what the bar renders (its test ids, the E-STOP's and Take control's
icons) and viser's own ``data-dock-*`` attributes, never a generated class name.
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class Row:
    """One pinned row: ``selector`` picks its wrapper, ``height_px`` its fixed height
    [CSS px]."""

    selector: str
    height_px: int


ESTOP_HEIGHT_PX = 52
"""Height of the E-STOP button itself [CSS px]."""
TAKE_HEIGHT_PX = 30
"""Height of the Take control button [CSS px]."""

CHIP_ROW_PX = 36
"""Height of the chip's row [CSS px]: the chip and up to two lines of its detail."""
CONTROL_ROW_PX = 34
"""Height of the control line [CSS px]: up to two lines."""
ENABLE_ROW_PX = 36
"""Height of the Enable (deadman) checkbox's row [CSS px], the element right after the
control line."""

ROWS = (
    Row("div:has(> button svg.icon-tabler-alert-octagon-filled)", ESTOP_HEIGHT_PX + 8),
    Row("div:has(> [data-testid=hf-chip-row])", CHIP_ROW_PX),
    Row("div:has(> [data-testid=hf-control])", CONTROL_ROW_PX),
    Row("div:has(> [data-testid=hf-control]) + div", ENABLE_ROW_PX),  # Enable (deadman)
    Row("div:has(> button svg.icon-tabler-hand-stop)", TAKE_HEIGHT_PX + 6),
)
"""The bar's rows, top to bottom, as viser wraps them (each element in a ``<div>``)."""

BAR_HEIGHT_PX = sum(row.height_px for row in ROWS)
"""The pinned bar's height [CSS px]."""

_PANEL = ".mantine-ScrollArea-viewport"
_HAS_BAR = ":has([data-testid=hf-chip-row])"
PHONE_MAX_EM = 36.0
"""viser's phone breakpoint (Mantine ``xs``) [em]: at most this wide, the bottom sheet."""


def _row_rules() -> list[str]:
    rules, top = [], 0
    for row in ROWS:
        rules.append(
            f"{_PANEL} {row.selector}{{position:sticky !important;top:{top}px;z-index:30;"
            f"height:{row.height_px}px;box-sizing:border-box;overflow:hidden;"
            "background:var(--mantine-color-body);margin-top:0 !important;}")
        top += row.height_px
    return rules


def bar_stylesheet() -> str:
    """The ``<style>`` element that pins the bar (see the module docstring)."""
    rules = [
        f"button:has(svg.icon-tabler-alert-octagon-filled){{height:{ESTOP_HEIGHT_PX}px "
        "!important;font-size:20px !important;font-weight:800 !important;}",
        f"button:has(svg.icon-tabler-hand-stop){{height:{TAKE_HEIGHT_PX}px !important;}}",
        # the Space key's hint only where there is a keyboard and a fine pointer
        "@media (hover:hover) and (pointer:fine){button:has(svg.icon-tabler-alert-octagon-"
        "filled) .mantine-Button-label::after{content:'\\00a0\\00a0(Space)';}}",
        # ancestors inside the scrolling area clip without becoming a scroll container
        f"{_PANEL} div{_HAS_BAR}{{overflow:clip !important;min-width:0 !important;}}",
        *_row_rules(),
        # the main panel (the one holding the bar) cannot be minimized: viser would
        # unmount the bar with its contents
        "[data-dock-minimize]{display:none !important;}",
        "[data-dock-unmergeable-header], [data-dock-unmergeable-header] *"
        "{pointer-events:none !important;}",
        # viser's toast "Software WebGL rendering detected" (orange, until closed) covers
        # the 3-D view; the HUD's frame rate tells how the page copes instead
        ".mantine-Notification-root[style*='orange']{display:none !important;}",
        # the phone's bottom sheet: its handle (which would fold it) takes no taps, and
        # it spans the phone's width
        f".mantine-Paper-root{_HAS_BAR} div[style*='cursor: pointer'][style*='height: 3.5em'],"
        f".mantine-Paper-root{_HAS_BAR} div[style*='cursor: pointer'][style*='height: 3.5em'] *"
        "{pointer-events:none !important;cursor:default !important;}",
        f"@media (max-width:{PHONE_MAX_EM}em){{"
        f".mantine-Paper-root{_HAS_BAR}{{width:100vw !important;left:0 !important;}}"
        f".mantine-Paper-root{_HAS_BAR} div[style*='width: 20em']{{width:100vw !important;}}"
        "}",
    ]
    return "<style>" + "".join(rules) + "</style>"
