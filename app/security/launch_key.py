"""The per-launch key of a server reachable from other machines (Jupyter's token).

Bound to anything but loopback, every page, API call and websocket needs the key: the
printed URL carries it (``?key=…``), the first visit stores it in a cookie
(``HttpOnly; SameSite=Strict``), programs may send it as ``X-Handsfree-Key``. The key is
random per launch and never written to disk.
"""

from __future__ import annotations

import secrets
from http.cookies import CookieError, SimpleCookie
from urllib.parse import parse_qs, urlsplit

from app.security.tokens import well_formed

KEY_HEADER = "X-Handsfree-Key"
KEY_QUERY = "key"


class LaunchKey:
    """secret: the key (random when None); cookie_port: the viewer's port, which names the
    cookie so that two servers on one host do not overwrite each other's key (cookies
    are per host, not per port)."""

    def __init__(self, cookie_port: int, secret: str | None = None) -> None:
        self.secret = secret or secrets.token_urlsafe(24)
        self.cookie_name = f"handsfree-key-{cookie_port}"

    def matches(self, candidate: str | None) -> bool:
        """Whether ``candidate`` is the key (constant-time; malformed input is not)."""
        return well_formed(candidate) and secrets.compare_digest(candidate, self.secret)

    def from_query(self, path: str) -> str | None:
        """The ``key`` query parameter of a request path, or None."""
        try:
            values = parse_qs(urlsplit(path).query).get(KEY_QUERY)
        except ValueError:
            return None
        return values[0] if values else None

    def from_cookie(self, cookie_header: str | None) -> str | None:
        """This server's key cookie from a ``Cookie`` header, or None."""
        if not cookie_header:
            return None
        try:
            morsel = SimpleCookie(cookie_header).get(self.cookie_name)
        except CookieError:
            return None
        return None if morsel is None else morsel.value

    def set_cookie_header(self) -> str:
        """The ``Set-Cookie`` value that keeps the key for the next requests."""
        return f"{self.cookie_name}={self.secret}; Path=/; HttpOnly; SameSite=Strict"


NEEDS_KEY_PAGE = """<!doctype html>
<html lang="en"><head><meta charset="utf-8"><title>Hands-Free: key needed</title></head>
<body style="font-family: sans-serif; max-width: 40em; margin: 4em auto">
<h1>This server needs its key</h1>
<p>This Hands-Free server is reachable from other machines, so it serves only visitors who
know the key it printed when it started. Open the full URL from its start-up message
(it ends in <code>?key=…</code>); the browser then remembers the key.</p>
</body></html>
"""
"""What a visitor without the key gets instead of the page."""
