"""What the calibration wizard has found so far, and how a step talks to the user.

The draft holds the results of the steps done in this session; nothing in it is written to
disk or used by the pipeline until the Save step. A step not redone falls back to the
active profile's part, so one step can be redone on its own.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from app.geometry.calibration_session import CalibrationSession
from app.security.page_text import md_text
from app.types import Frame

_MAX_CHARS = 2000
"""Longest step message shown [characters] (they quote errors, which may be long)."""

FrameGetter = Callable[[], "np.ndarray | Frame | None"]
"""Returns the newest camera image: (H, W, 3) uint8 BGR, a :class:`Frame`, or None."""


def frame_image(item: np.ndarray | Frame | None) -> np.ndarray | None:
    """The BGR image of what a :data:`FrameGetter` returned (None when there is none)."""
    if item is None:
        return None
    image = item.image_bgr if isinstance(item, Frame) else item
    image = np.asarray(image)
    if image.ndim != 3 or image.shape[2] != 3 or image.dtype != np.uint8:
        return None
    return image


WizardDraft = CalibrationSession
"""What this wizard session has found (in memory only): the headless
:class:`~app.geometry.calibration_session.CalibrationSession`, whose rules (duplicate views,
tilted planes, assembling the profile) the steps apply."""


class StepMessage:
    """A markdown line at the top of a step that says what happened and what to do next.

    ``error`` texts start with "Problem:" so a user (and a test) can tell them apart. A
    problem after a success keeps that success in view (a failed retry never hides a good
    fit, which the step keeps).
    """

    TOP_ORDER = -10.0
    """GUI order below every default order: the line sorts first in its step's folder."""

    def __init__(self, server, initial: str = "") -> None:
        self._handle = server.gui.add_markdown(initial or " ", order=self.TOP_ORDER)
        self.text = initial
        self.level = "info"
        self._last_ok = ""

    def _set(self, level: str, text: str) -> None:
        self.level, self.text = level, text
        shown = md_text(text, _MAX_CHARS)
        if level == "error" and self._last_ok:
            kept = md_text(self._last_ok, _MAX_CHARS)
            shown = f"{shown}\n\nThe last good result is kept: {kept}"
        elif level == "ok":
            self._last_ok = text
        self._handle.content = shown

    def info(self, text: str) -> None:
        """A neutral instruction."""
        self._set("info", text)

    def ok(self, text: str) -> None:
        """A success, with the figures that show how good it is."""
        self._set("ok", f"Done: {text}")

    def error(self, text: str) -> None:
        """A failure: what went wrong and what to do about it."""
        self._set("error", f"Problem: {text}")


def mm(values: np.ndarray | float, digits: int = 1) -> str:
    """Metres → a millimetre string: 0.0123 → "12.3", (2,) → "(12.3, 4.5)"."""
    arr = np.atleast_1d(np.asarray(values, dtype=float)) * 1e3
    parts = [f"{v:.{digits}f}" for v in arr]
    return parts[0] if np.ndim(values) == 0 else "(" + ", ".join(parts) + ")"
