"""A widget's value is one of the values it offers: the check of every page input.

viser sets whatever value a page sends on the widget's server-side state (cast to the
type of the old value) before any callback runs: a Source dropdown sent ``folder:/home``
opened that folder, ``url:http://…`` made the server fetch a URL, a Number sent 1e9 or
NaN passed its min and max. :func:`refusal` says why a message's updates are not what the
widget offers; :class:`app.security.viser_gate.ViserGate` asks it before anything else
(for every viewer, the controller too). Sources, files and URLs the page does not offer
are for the command line only.
"""

from __future__ import annotations

import math
from typing import Any

from viser import _messages as msg

from app.security.page_text import unshowable_at

MAX_TEXT_CHARS = 2000
"""Longest value a text field takes from a page [characters]."""

_CHOICES = (msg.GuiDropdownProps, msg.GuiButtonGroupProps)
_NUMBERS = (msg.GuiSliderProps, msg.GuiNumberProps)
_VECTORS = {msg.GuiVector2Props: 2, msg.GuiVector3Props: 3}
_TOLERANCE = 1e-9


def _is_number(value: Any) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool) \
        and math.isfinite(value)


def _outside(value: float, low: float | None, high: float | None) -> bool:
    return (low is not None and value < low - _TOLERANCE) or \
        (high is not None and value > high + _TOLERANCE)


def _number_refusal(label: str, value: Any, props, current: Any) -> str | None:
    if not _is_number(value):
        return f"{label} takes a finite number, not {value!r}"
    if _outside(value, props.min, props.max):
        return f"{label} takes {props.min} to {props.max}, not {value!r}"
    if isinstance(current, int) and not isinstance(current, bool) and value != int(value):
        return f"{label} takes whole numbers, not {value!r}"
    return None


def _vector_refusal(label: str, value: Any, props, size: int) -> str | None:
    if not isinstance(value, (list, tuple)) or len(value) != size \
            or not all(_is_number(v) for v in value):
        return f"{label} takes {size} finite numbers, not {value!r}"
    for i, v in enumerate(value):
        low = None if props.min is None else props.min[i]
        high = None if props.max is None else props.max[i]
        if _outside(v, low, high):
            return f"{label}'s component {i + 1} takes {low} to {high}, not {v!r}"
    return None


def _text_refusal(label: str, value: Any, multiline: bool) -> str | None:
    if not isinstance(value, str):
        return f"{label} takes text, not {type(value).__name__}"
    if len(value) > MAX_TEXT_CHARS:
        return f"{label} takes at most {MAX_TEXT_CHARS} characters, not {len(value)}"
    at = unshowable_at(value, allow_newlines=multiline)
    if at is not None:
        return (f"{label}: character {at + 1} (U+{ord(value[at]):04X}) is a control "
                "character or not valid Unicode; type plain text")
    return None


def refusal(state, updates: dict) -> str | None:
    """Why ``updates`` (a page's ``GuiUpdateMessage.updates``) may not go to the widget
    whose viser state is ``state``, or None when they are a value it offers."""
    if list(updates) != ["value"]:
        return "a page may change only a widget's value"
    value = updates["value"]
    props = state.props
    label = f"'{getattr(props, 'label', 'the widget')}'"
    if isinstance(props, _CHOICES):
        if not isinstance(value, str) or value not in props.options:
            return (f"{value!r} is not one of {label}'s choices (other values are for the "
                    "command line)")
        return None
    if isinstance(props, _NUMBERS):
        return _number_refusal(label, value, props, state.value)
    if type(props) in _VECTORS:
        return _vector_refusal(label, value, props, _VECTORS[type(props)])
    if isinstance(props, (msg.GuiCheckboxProps, msg.GuiButtonProps)):
        return None if isinstance(value, bool) else f"{label} takes true or false"
    if isinstance(props, msg.GuiTextProps):
        return _text_refusal(label, value, props.multiline)
    return f"{label} takes no value from a page"
