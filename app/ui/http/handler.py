"""The base of the HTTP API's handlers (``app/ui/http/server.py``): the checks every request goes
through (Host, key, Origin, the control token's form and lease), JSON bodies (a malformed one
is answered 400 here) and JSON answers.

The handlers read the server through :class:`ApiContext`, so this module needs nothing of
``server.py`` (which imports it).
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any, Protocol

import tornado.web

from app.errors import InvalidInputError
from app.security import strict_json
from app.security.json_body import parse_json_body
from app.security.policy import WebPolicy
from app.security.tokens import well_formed
from app.security.tornado_guard import enforce

if TYPE_CHECKING:
    from app.record.recorder import Recorder
    from app.security.gate import ControlGate
    from app.sources import PushSource
    from app.teleop.control_arbiter import ControlArbiter
    from app.teleop.loop import Pipeline
    from app.teleop.session import TeleopSession


class ApiContext(Protocol):
    """What the handlers read of the server (:class:`app.ui.http.server.ApiServer`)."""

    session: TeleopSession
    policy: WebPolicy
    gate: ControlGate
    pipeline: Pipeline
    arbiter: ControlArbiter
    viewer_url: str
    lease_s: float
    recorder: Recorder | None

    def push_source(self) -> PushSource | None: ...

    async def decode(self, source: PushSource, data: bytes, arrival_s: float) -> bool: ...


class ApiHandler(tornado.web.RequestHandler):
    """Every API route's base: the web policy first, then the token's lease; answers are
    strict JSON."""

    def initialize(self, api: ApiContext) -> None:
        self.api = api

    def prepare(self) -> None:
        if not enforce(self, self.api.policy):      # Host, key, Origin, JSON-only commands
            return
        # any request that carries the controller's token keeps its lease alive
        token = self.token()
        if token is not None and not well_formed(token):
            self.reply(403, {"error": "malformed control token (expected the URL-safe token "
                                      "that POST /api/control returned)"})
            return
        if token is not None:
            self.api.arbiter.check_token(token)

    def write_error(self, status_code: int, **kwargs: Any) -> None:
        # tornado's own refusals (405, bad requests) answered as JSON like ours
        self.reply(status_code, {"error": self._reason})

    def reply(self, status: int, body: dict[str, Any]) -> None:
        self.set_status(status)
        self.set_header("Content-Type", "application/json")
        self.set_header("Cache-Control", "no-store")
        self.finish(strict_json.dumps(body))

    def token(self) -> str | None:
        auth = self.request.headers.get("Authorization", "")
        if auth.startswith("Bearer "):
            return auth[len("Bearer "):].strip()
        return self.request.headers.get("X-Control-Token")

    def json_body(self) -> Any:
        """The request's JSON body (None when empty); a malformed one is answered 400 here
        and ends the request (``tornado.web.Finish``), so a handler never sees it."""
        try:
            return parse_json_body(self.request.body)
        except InvalidInputError as exc:
            self.reply(400, {"error": str(exc)})
            raise tornado.web.Finish() from exc

    def refuse_control(self, message: str) -> None:
        """403 for a request that needs control; when its token lost control, the
        answer says why (``control_lost``) instead of ``message``."""
        reason = self.api.arbiter.lost_reason(self.token())
        if reason is None:
            self.reply(403, {"error": message})
            return
        self.reply(403, {"error": f"control lost: {reason}; take control again (POST "
                                  "/api/control)", "control_lost": reason})


class NotFound(ApiHandler):
    """Any other path: a JSON 404 like every other answer of the API."""

    def prepare(self) -> None:
        super().prepare()
        if not self._finished:
            self.reply(404, {"error": f"no such endpoint {self.request.path!r}; the endpoints "
                                      "are listed in docs/api.md"})
