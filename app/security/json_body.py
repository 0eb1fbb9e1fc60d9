"""Strict parsing of a JSON request body: UTF-8 without a BOM, bounded size and depth.

``json.loads`` on bytes guesses the encoding (a BOM is silently accepted), raises
``UnicodeDecodeError`` for invalid UTF-8 and ``RecursionError`` for deep nesting; each of
those reached the HTTP server as a 500. Here every one is an :class:`InvalidInputError`
that names what was wrong.
"""

from __future__ import annotations

import json
from typing import Any

from app.errors import InvalidInputError

MAX_JSON_BYTES = 64 * 1024
"""Largest JSON body accepted, in [bytes] (a command is a few dozen)."""
MAX_JSON_DEPTH = 16
"""Deepest nesting of arrays and objects accepted (a command has depth 1)."""


def _depth(text: str) -> int:
    """The deepest bracket nesting of ``text``, outside string literals."""
    depth = deepest = 0
    in_string = escaped = False
    for ch in text:
        if in_string:
            if escaped:
                escaped = False
            elif ch == "\\":
                escaped = True
            elif ch == '"':
                in_string = False
        elif ch == '"':
            in_string = True
        elif ch in "[{":
            depth += 1
            deepest = max(deepest, depth)
        elif ch in "]}":
            depth -= 1
    return deepest


def parse_json_body(raw: bytes | None, max_bytes: int = MAX_JSON_BYTES,
                    max_depth: int = MAX_JSON_DEPTH) -> Any:
    """The JSON value of a request body (None for an empty body).

    Raises InvalidInputError for a body over ``max_bytes``, not UTF-8, starting with a BOM,
    nested deeper than ``max_depth`` or not JSON.
    """
    if not raw:
        return None
    if len(raw) > max_bytes:
        raise InvalidInputError(f"JSON body of {len(raw)} bytes is larger than {max_bytes}")
    if raw.startswith(b"\xef\xbb\xbf"):
        raise InvalidInputError("JSON body starts with a byte-order mark; send plain UTF-8")
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise InvalidInputError(f"request body is not UTF-8 (byte {exc.start}); send UTF-8 "
                                "JSON") from None
    if _depth(text) > max_depth:
        raise InvalidInputError(f"JSON body is nested deeper than {max_depth} levels")
    try:
        return json.loads(text)
    except (json.JSONDecodeError, RecursionError) as exc:
        raise InvalidInputError(f"request body is not JSON: {exc}") from None
