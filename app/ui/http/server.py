"""The HTTP API and the browser-capture endpoint, on a second port beside viser.

viser serves its page and websocket from one ``websockets`` server whose HTTP side answers
GET requests for its own files only, with no hook for routes of ours and no POST at all.
So this small tornado server runs on ``api_port`` (default: the viser port + 1) in its own
thread and event loop:

- ``GET /api/health``, ``GET /api/state`` (the newest snapshot as JSON);
- ``POST /api/control`` takes control (a token), ``DELETE /api/control`` gives it back,
  ``GET /api/control`` with the token says whether it still holds control (403 and the
  reason once lost); every request carrying the token keeps it alive;
- ``POST /api/command`` with ``Authorization: Bearer TOKEN``: mode, N, K_s, enable,
  estop, reset, home; without the controller's token → 403 (with ``control_lost``, the
  reason, when the token lost control), except a bare ``{"estop": true}``, which anyone
  may send (stopping is never refused); Enable while the e-stop is latched → 409;
- ``POST /api/estop`` (no body, or ``{"estop": true}``): the e-stop, from anyone; the
  e-stop port (``estop_port.py``) serves the same route from a process of its own;
- ``POST /api/frame`` (a JPEG body, ``Content-Type: image/jpeg``) and the same-origin
  websocket ``/ws/frames`` (binary JPEG messages,
  one JSON acknowledgement per frame) feed the ``browser`` source;
- ``GET /api/preview.jpg``: the newest processed frame, small, with its hands drawn
  (``app.ui.http.preview``), the capture page's preview;
- ``/`` and ``/assets/*``: the capture page from ``frontend_assets/``.
"""

from __future__ import annotations

import asyncio
import concurrent.futures
import threading
import time
from dataclasses import dataclass
from pathlib import Path

import tornado.httpserver
import tornado.netutil
import tornado.web
import tornado.websocket

from app.errors import EStopLatchedError, InvalidInputError, NotInControlError
from app.seam.commands import EStop, HttpClient
from app.security import limits, strict_json
from app.security.gate import action_of
from app.security.image_header import ImageTooLargeError
from app.security.policy import WebPolicy
from app.security.tornado_guard import enforce
from app.sources import PushSource
from app.teleop.session import TeleopSession
from app.ui.commands import commands_from_json
from app.ui.http.handler import ApiHandler, NotFound
from app.ui.http.preview import preview_reply
from app.ui.http.record import record_request, record_status
from app.worker import Worker

MAX_FRAME_BYTES = 8 * 1024 * 1024
"""Largest accepted frame upload in [bytes]."""


class _Health(ApiHandler):
    def get(self) -> None:
        snap = self.api.pipeline.snapshot()
        self.reply(200, {"ok": self.api.pipeline.running and not snap.errors,
                         "worker_running": self.api.pipeline.running,
                         "source": snap.source, "source_status": snap.source_stats.status,
                         "demo": snap.is_demo, "errors": list(snap.errors),
                         "viewer_url": self.api.viewer_url})


class _State(ApiHandler):
    def get(self) -> None:
        body = self.api.pipeline.snapshot().to_json()
        holder = self.api.arbiter.holder
        body["control"] = {"held": holder is not None,
                           "by": None if holder is None else holder.label}
        body["settings"] = self.api.session.rules.settings()
        self.reply(200, body)


class _Control(ApiHandler):
    def post(self) -> None:
        token = self.api.arbiter.take_http()
        if token is None:
            holder = self.api.arbiter.holder
            self.reply(409, {"error": f"control is held by {holder.label if holder else '?'}; "
                                      "you can view only"})
            return
        self.reply(200, {"token": token, "lease_s": self.api.lease_s})

    def get(self) -> None:
        if self.api.arbiter.check_token(self.token()):    # also renews the lease
            self.reply(200, {"held": True, "lease_s": self.api.lease_s})
        else:
            self.refuse_control("this token does not hold control (POST /api/control to "
                                "take it)")

    def delete(self) -> None:
        if self.api.arbiter.release_token(self.token()):
            self.reply(200, {"released": True})
        else:
            self.refuse_control("this token does not hold control")


class _Command(ApiHandler):
    def post(self) -> None:
        body = self.json_body()
        if not self.api.gate.http_may(self.token(), action_of(body)):
            self.refuse_control("commands need the controller's token (POST /api/control to "
                                "take control; send it as 'Authorization: Bearer TOKEN'); "
                                "only a bare estop is accepted from anyone")
            return
        try:
            settings = self.api.session.apply(commands_from_json(body),
                                              HttpClient(self.token()))
        except NotInControlError as exc:
            self.reply(403, {"error": str(exc)})
            return
        except EStopLatchedError as exc:
            self.reply(409, {"error": str(exc)})
            return
        except InvalidInputError as exc:
            self.reply(400, {"error": str(exc)})
            return
        self.reply(200, {"ok": True, "settings": settings})


class _EStop(ApiHandler):
    """``POST /api/estop``: the e-stop alone, from anyone (as a bare ``{"estop": true}``);
    the same route as the e-stop port's, which a flood cannot delay."""

    def post(self) -> None:
        body = self.json_body()
        if body is not None and (not isinstance(body, dict) or body.get("estop", True) is not True):
            self.reply(400, {"error": 'the body, if any, is a JSON object such as {"estop": true}'})
            return
        settings = self.api.session.apply(EStop(), HttpClient(self.token()))
        self.reply(200, {"ok": True, "estop": True, "settings": settings})


class _Frame(ApiHandler):
    async def post(self) -> None:
        source = self.api.push_source()
        if source is None:
            self.reply(409, {"error": "the app is not reading pushed frames; start it with "
                                      "--source browser or choose 'browser' as the source"})
            return
        content_type = self.request.headers.get("Content-Type", "").split(";")[0].strip()
        if content_type != "image/jpeg":
            self.reply(415, {"error": f"send the frame as a JPEG body with 'Content-Type: "
                                      f"image/jpeg' (got {content_type or 'none'!r})"})
            return
        if len(self.request.body) > MAX_FRAME_BYTES:
            self.reply(413, {"error": f"frame larger than {MAX_FRAME_BYTES} bytes"})
            return
        try:
            source.check_size(self.request.body)
        except ImageTooLargeError as exc:
            self.reply(413, {"accepted": False, "error": str(exc)})
            return
        accepted = await self.api.decode(source, self.request.body, time.monotonic())
        stats = source.stats
        if accepted:
            self.reply(200, {"accepted": True, "frames": stats.frames, "dropped": stats.dropped})
        else:
            self.reply(422, {"accepted": False, "error": stats.last_error,
                             "dropped": stats.dropped})


class _FrameSocket(tornado.websocket.WebSocketHandler):
    """Binary messages are frames; each gets ``{"accepted", "dropped", "error"}`` back, and a
    well-behaved client sends its next frame only then (no queue builds up).

    Tornado's same-origin check stays on: pushed frames can move the robot, so a page from
    another site must not be able to open this socket in the user's browser (clients that
    send no Origin header, such as scripts, are let through)."""

    def initialize(self, api: ApiServer) -> None:
        self.api = api

    def prepare(self) -> None:
        enforce(self, self.api.policy)              # Host, key and Origin, as on every route

    def check_origin(self, origin: str) -> bool:
        return True                                  # checked in prepare, by the policy

    async def on_message(self, message: str | bytes) -> None:
        arrival = time.monotonic()
        source = self.api.push_source()
        if source is None:
            self.write_message(strict_json.dumps({
                "accepted": False,
                "error": "the app is not reading browser frames (choose the 'browser' source)"}))
            return
        if isinstance(message, str):
            self.write_message(strict_json.dumps({"accepted": False,
                                                  "error": "send JPEG frames as binary messages"}))
            return
        try:
            source.check_size(message)
        except ImageTooLargeError as exc:
            self.write_message(strict_json.dumps({"accepted": False, "error": str(exc),
                                                  "dropped": source.stats.dropped}))
            return
        accepted = await self.api.decode(source, message, arrival)
        stats = source.stats
        self.write_message(strict_json.dumps({"accepted": accepted, "dropped": stats.dropped,
                                              "error": "" if accepted else stats.last_error}))


class _Index(tornado.web.RequestHandler):
    def initialize(self, api: ApiServer) -> None:
        self.api = api

    def prepare(self) -> None:
        enforce(self, self.api.policy)

    def get(self) -> None:
        self.redirect("/assets/capture.html")


class _Static(tornado.web.StaticFileHandler):
    def initialize(self, api: ApiServer, path: str) -> None:  # type: ignore[override]  # tornado passes the route's kwargs
        super().initialize(path)
        self.api = api

    def prepare(self) -> None:
        enforce(self, self.api.policy)


class _Record(ApiHandler):
    def get(self) -> None:
        self.reply(*record_status(self.api.recorder))

    def post(self) -> None:
        self.reply(*record_request(self.api.session, HttpClient(self.token()), self.json_body))


class _Preview(ApiHandler):
    async def get(self) -> None:
        status, body = await preview_reply(self.api.pipeline.snapshot(),
                                           self.get_query_argument("width", "320"))
        if isinstance(body, dict):
            self.reply(status, body)
            return
        self.set_status(status)
        if not body:
            self.finish()
            return
        self.set_header("Content-Type", "image/jpeg")
        self.set_header("Cache-Control", "no-store")
        self.finish(body)


@dataclass(frozen=True)
class ApiBind:
    """Where and how the API serves.

    host, port: bind address and port (0: the OS chooses; see :attr:`ApiServer.port`).
    policy: the Host / key / Origin checks every request goes through first.
    viewer_url: the viser page's URL, shown by the capture page.
    assets_dir: the ``frontend_assets`` folder.
    """

    host: str
    port: int
    policy: WebPolicy
    viewer_url: str
    assets_dir: Path


class ApiServer:
    """The tornado server in its own thread.

    session: what the routes read (its pipeline, arbiter, episode recorder, control lease)
        and command (``TeleopSession.apply``: who may, in which order).
    bind: where and how to serve.
    """

    def __init__(self, session: TeleopSession, bind: ApiBind) -> None:
        self.session = session
        self.policy = bind.policy
        self.gate = session.gate
        self.pipeline = session.pipeline
        self.arbiter = session.arbiter
        self.viewer_url = bind.viewer_url
        self.lease_s = session.config.server.control_lease_s
        self.recorder = session.episode_recorder
        self._assets = bind.assets_dir
        self._host = bind.host
        self._port = bind.port
        self._loop: asyncio.AbstractEventLoop | None = None
        self._sockets: list = []
        self._ready = threading.Event()
        self._worker = Worker("api-server", self._serve)
        self._server: tornado.httpserver.HTTPServer | None = None
        self._decoder = concurrent.futures.ThreadPoolExecutor(2, "frame-decode")

    async def decode(self, source: PushSource, data: bytes, arrival_s: float) -> bool:
        """``source.push_jpeg`` on the decoder threads, never on this server's event loop
        (an e-stop must not wait behind a decode)."""
        loop = asyncio.get_running_loop()
        return await loop.run_in_executor(self._decoder, source.push_jpeg, data, arrival_s)

    def push_source(self) -> PushSource | None:
        """The running source when it takes pushed frames, else None."""
        source = self.pipeline.source
        return source if isinstance(source, PushSource) else None

    @property
    def port(self) -> int:
        """The bound port (valid after :meth:`start`)."""
        return self._port

    def start(self) -> None:
        """Bind and serve in a background thread; returns once listening."""
        sockets = tornado.netutil.bind_sockets(self._port, address=self._host,
                                               backlog=limits.API_BACKLOG)
        self._port = sockets[0].getsockname()[1]
        self._sockets = sockets
        self._worker.start()
        self._ready.wait(5.0)

    def _serve(self) -> None:
        """The worker's one step: serve until :meth:`stop` (then the worker ends)."""
        self._worker.request_stop()  # one run: the loop below returns only when stopped
        sockets, ready = self._sockets, self._ready
        loop = asyncio.new_event_loop()
        asyncio.set_event_loop(loop)
        self._loop = loop
        args = {"api": self}
        app = tornado.web.Application([
            (r"/", _Index, args),
            (r"/api/health", _Health, args),
            (r"/api/state", _State, args),
            (r"/api/control", _Control, args),
            (r"/api/command", _Command, args),
            (r"/api/estop", _EStop, args),
            (r"/api/frame", _Frame, args),
            (r"/api/record", _Record, args),
            (r"/api/preview.jpg", _Preview, args),
            (r"/ws/frames", _FrameSocket, args),
            (r"/assets/(.*)", _Static, {"api": self, "path": str(self._assets)}),
        ], websocket_max_message_size=MAX_FRAME_BYTES, default_handler_class=NotFound,
            default_handler_args=args)

        async def begin() -> None:
            self._server = tornado.httpserver.HTTPServer(app, max_body_size=MAX_FRAME_BYTES)
            self._server.add_sockets(sockets)
            ready.set()

        loop.run_until_complete(begin())
        loop.run_forever()
        loop.run_until_complete(loop.shutdown_asyncgens())
        loop.close()

    def stop(self) -> None:
        """Stop serving and join the thread."""
        loop = self._loop
        if loop is None:
            return

        def _halt() -> None:
            if self._server is not None:
                self._server.stop()
            loop.stop()

        loop.call_soon_threadsafe(_halt)
        self._worker.join(timeout_s=5.0)
        self._decoder.shutdown(wait=False, cancel_futures=True)
