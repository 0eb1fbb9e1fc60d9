"""Text that reaches a page is text: the one helper for strings from outside the code.

viser renders a Markdown element's raw HTML (and an HTML element is HTML), so a string from
a person (a record task, a profile name), a file, a URL, a device (a camera's name) or an
exception, put into such an element as it is, can add elements, styles and scripts to
every viewer's page (``pick <style>…</style>`` hid the E-STOP). Every such string goes
through :func:`md_text` (into Markdown) or :func:`html_text` (into HTML) here, which make
it plain text: one line, no control or direction-override characters, no lone surrogates,
at most ``max_chars`` long, every character that Markdown or HTML would read as markup
escaped. :func:`checked_text` is the stricter rule for text a person gives the app to keep
(a task): refused with the reason instead of repaired.
"""

from __future__ import annotations

import html
import re

from app.errors import InvalidInputError

MAX_SHOWN_CHARS = 600
"""Longest text shown from one string [characters]; longer is cut with an ellipsis."""

_UNSHOWABLE = re.compile("[\x00-\x1f\x7f-\x9f\u2028\u2029\u200e\u200f\u202a-\u202e"
                         "\u2066-\u2069\ud800-\udfff]")
"""Control characters, line and paragraph separators, direction marks and overrides (they
reorder what follows on screen), lone surrogates (not Unicode)."""

_MD_ENTITY = {"&": "&amp;", "<": "&lt;", ">": "&gt;"}
_MD_PUNCTUATION = frozenset("\\`*_[]#|~")
"""The ASCII punctuation that starts Markdown in a line: escapes, code spans, emphasis,
links and images, headings, table cells, strike-through; each gets CommonMark's backslash
escape (``&``, ``<``, ``>`` become entities instead, so no raw HTML can start)."""


def plain(value: object, max_chars: int = MAX_SHOWN_CHARS) -> str:
    """``value`` as one line of showable text: unshowable characters become a space
    (a lone surrogate U+FFFD), runs of blanks one space, cut to ``max_chars``."""
    text = str(value)
    text = _UNSHOWABLE.sub(lambda m: "\ufffd" if "\ud800" <= m.group() <= "\udfff" else " ",
                           text)
    text = " ".join(text.split())
    if len(text) > max_chars:
        text = text[:max_chars - 1] + "…"
    return text


def html_text(value: object, max_chars: int = MAX_SHOWN_CHARS) -> str:
    """``value`` as plain text inside HTML (element content or a quoted attribute)."""
    return html.escape(plain(value, max_chars), quote=True)


def md_text(value: object, max_chars: int = MAX_SHOWN_CHARS) -> str:
    """``value`` as plain text inside Markdown: no emphasis, link, heading, table cell,
    code span or HTML can come out of it."""
    out = []
    for ch in plain(value, max_chars):
        if ch in _MD_ENTITY:
            out.append(_MD_ENTITY[ch])
        elif ch in _MD_PUNCTUATION:
            out.append("\\" + ch)
        else:
            out.append(ch)
    return "".join(out)


def unshowable_at(text: str, allow_newlines: bool = False) -> int | None:
    """The index of the first control, direction-override or lone-surrogate character in
    ``text`` (newlines allowed with ``allow_newlines``), or None."""
    for match in _UNSHOWABLE.finditer(text):
        if not (allow_newlines and match.group() in "\n\r\t"):
            return match.start()
    return None


def checked_text(value: object, what: str, max_chars: int) -> str:
    """``value`` (a person's text the app keeps, e.g. a record task) with its blanks
    collapsed; raises InvalidInputError saying why when it is not a string, empty, longer
    than ``max_chars``, not valid Unicode or holds control characters."""
    if not isinstance(value, str):
        raise InvalidInputError(f"the {what} must be text, not {type(value).__name__}")
    for i, ch in enumerate(value):
        if "\ud800" <= ch <= "\udfff":
            raise InvalidInputError(f"the {what} is not valid Unicode: a lone surrogate "
                                    f"U+{ord(ch):04X} at character {i}; send UTF-8 text")
        if _UNSHOWABLE.match(ch):
            raise InvalidInputError(f"the {what} holds the control character U+{ord(ch):04X} "
                                    f"at character {i}; type it on one line, without "
                                    "control or direction-override characters")
    text = " ".join(value.split())
    if not text:
        raise InvalidInputError(f"the {what} is empty")
    if len(text) > max_chars:
        raise InvalidInputError(f"the {what} is {len(text)} characters long; "
                                f"at most {max_chars}")
    return text
