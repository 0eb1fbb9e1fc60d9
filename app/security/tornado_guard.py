""":class:`WebPolicy` for the HTTP API's tornado handlers (called from each ``prepare``)."""

from __future__ import annotations

import tornado.web

from app.security import strict_json
from app.security.launch_key import NEEDS_KEY_PAGE
from app.security.policy import RequestFacts, WebPolicy

JSON_ONLY = frozenset({"/api/control", "/api/command", "/api/estop", "/api/record"})
"""Paths whose POST bodies must be ``application/json``: a cross-site "simple" request
(``text/plain``, a form) cannot carry that type without a CORS preflight, which we never
grant."""


def enforce(handler: tornado.web.RequestHandler, policy: WebPolicy) -> bool:
    """Check ``handler``'s request; when refused, answer it (403 / 415, or the "needs its
    key" page) and return False. Websocket handshakes and every request but GET / HEAD
    must come from the page's own origin."""
    request = handler.request
    headers = request.headers
    websocket = headers.get("Upgrade", "").lower() == "websocket"
    verdict = policy.check(RequestFacts.from_headers(
        headers.get_list, request.uri or "/",
        same_origin_required=websocket or request.method not in ("GET", "HEAD", "OPTIONS")))
    if not verdict.ok:
        handler.set_status(verdict.status)
        handler.set_header("Cache-Control", "no-store")
        if verdict.key_page and not request.path.startswith("/api/") and not websocket:
            handler.set_header("Content-Type", "text/html; charset=utf-8")
            handler.finish(NEEDS_KEY_PAGE)
        else:
            handler.set_header("Content-Type", "application/json")
            handler.finish(strict_json.dumps({"error": verdict.message}))
        return False
    if verdict.set_cookie is not None:
        handler.add_header("Set-Cookie", verdict.set_cookie)
    content_type = headers.get("Content-Type", "").split(";")[0].strip().lower()
    has_body = bool(request.body) or "Content-Type" in headers
    if request.method == "POST" and request.path in JSON_ONLY and has_body \
            and content_type != "application/json":
        handler.set_status(415)
        handler.set_header("Content-Type", "application/json")
        handler.finish(strict_json.dumps({"error": f"send commands as 'Content-Type: "
                                            f"application/json' (got {content_type or 'none'!r})"}))
        return False
    return True
