"""What a well-formed secret (control token, launch key) looks like on the wire.

Our secrets are ``secrets.token_urlsafe`` strings: URL-safe base64 letters. Anything else
(non-ASCII, control characters, kilobytes) is refused before it reaches a comparison —
``secrets.compare_digest`` raises TypeError on non-ASCII text, which was a 500 on every
endpoint.
"""

from __future__ import annotations

import re
from typing import TypeGuard

MAX_SECRET_CHARS = 128
"""Longest token accepted, in characters (ours have 32 to 43)."""
_URLSAFE = re.compile(r"[A-Za-z0-9_\-]+")


def well_formed(secret: object) -> TypeGuard[str]:
    """True when ``secret`` could be one of our tokens (URL-safe base64, <= 128 chars)."""
    return (isinstance(secret, str) and 0 < len(secret) <= MAX_SECRET_CHARS
            and _URLSAFE.fullmatch(secret) is not None)
