"""The hook that puts :class:`WebPolicy` in front of viser's own server.

viser (1.1.x) serves its page and its websocket from one ``websockets`` server that it
builds inside a background thread, passing ``process_request=`` its static-file handler;
it offers no option for a request check of ours. ``process_request`` is the websockets
server's documented per-request hook (it runs for every HTTP request and websocket
handshake before anything else, and may answer it), so that is where the policy goes:
while ``viser.ViserServer`` starts, viser's module-level reference to the ``websockets``
package is replaced by an overlay whose ``asyncio.server.serve`` wraps the
``process_request`` viser passes. Only viser's module sees the overlay, only during its
start (under a lock), and the start fails loudly when viser did not go through it (a
viser whose internals changed), so the page is never served unguarded. The viser range
this relies on is pinned in ``pyproject.toml``. The same hook puts the app's own HTML
(``page_head``: the boot script of ``app.ui.page.boot_script``) at the start of the page's
``<head>``.

The same overlay bounds what one viewer can make the server hold (message size, buffered
messages) and lengthens the listen queue (:mod:`app.security.limits`). The same start
refuses a busy port: viser would silently try the next one.
"""

from __future__ import annotations

import gzip
import http
import socket
import threading
from typing import Any

from app.errors import ConfigError
from app.security import limits
from app.security.launch_key import NEEDS_KEY_PAGE
from app.security.policy import RequestFacts, WebPolicy

_START_LOCK = threading.Lock()


class _Overlay:
    """An object that answers ``overrides`` first and everything else from ``base``."""

    def __init__(self, base: Any, **overrides: Any) -> None:
        self._base = base
        self.__dict__.update(overrides)

    def __getattr__(self, name: str) -> Any:
        return getattr(self._base, name)


class _LongQueue:
    """The websockets server viser enters, its listen queue lengthened once it is bound.

    asyncio passes ``backlog`` both to ``listen()`` and as the number of connections it
    accepts in one turn of the event loop: a long queue that way would let a flood run
    thousands of accepts before the loop reads a viewer's E-STOP. So the server starts with
    :data:`~app.security.limits.ACCEPT_BATCH` and its sockets are then listened on again
    with :data:`~app.security.limits.LISTEN_BACKLOG` (Linux updates a listening socket's
    queue length in place)."""

    def __init__(self, inner: Any) -> None:
        self._inner = inner

    async def __aenter__(self) -> Any:
        served = await self._inner.__aenter__()
        for sock in served.server.sockets:
            with sock.dup() as same:  # the same listening socket, another descriptor
                same.listen(limits.LISTEN_BACKLOG)
        return served

    async def __aexit__(self, *exc: Any) -> Any:
        return await self._inner.__aexit__(*exc)

    def __getattr__(self, name: str) -> Any:
        return getattr(self._inner, name)


class _PageHead:
    """viser's page (its ``index.html``) with ``html`` put at the start of its ``<head>``,
    made once per body viser serves (plain or gzip)."""

    def __init__(self, html: str) -> None:
        self._html = html.encode()
        self._made: dict[bytes, bytes] = {}
        self._lock = threading.Lock()

    def applies(self, path: str) -> bool:
        """Whether a request for ``path`` is answered with viser's page."""
        return bool(self._html) and path.split("?", 1)[0] in ("/", "/index.html")

    def rewrite(self, response) -> None:
        """Put the html into ``response`` (websockets' Response of viser's page), in
        place; a response that is not the page (an error, another type) is left as is."""
        headers = response.headers
        if response.status_code != 200 or \
                not headers.get("Content-Type", "").startswith("text/html"):
            return
        with self._lock:
            body = self._made.get(response.body)
            if body is None:
                body = self._made[response.body] = self._insert(
                    response.body, headers.get("Content-Encoding") == "gzip")
        response.body = body
        del headers["Content-Length"]
        headers["Content-Length"] = str(len(body))

    def _insert(self, body: bytes, gzipped: bool) -> bytes:
        page = gzip.decompress(body) if gzipped else body
        at = page.find(b"<head>")
        if at < 0:
            raise RuntimeError("viser's page has no <head>: this viser version is not "
                               "supported (see pyproject.toml)")
        at += len(b"<head>")
        page = page[:at] + self._html + page[at:]
        return gzip.compress(page) if gzipped else page


def _guarded_process_request(policy: WebPolicy, inner, head: _PageHead):
    from websockets.datastructures import Headers
    from websockets.http11 import Response

    def process_request(connection, request):
        headers = request.headers
        websocket = any(v.lower() == "websocket" for v in headers.get_all("Upgrade"))
        verdict = policy.check(RequestFacts.from_headers(
            headers.get_all, request.path, same_origin_required=websocket))
        if not verdict.ok:
            if verdict.key_page and not websocket:
                body = NEEDS_KEY_PAGE.encode()
                return Response(http.HTTPStatus.FORBIDDEN, "Forbidden", Headers({
                    "Content-Type": "text/html; charset=utf-8",
                    "Content-Length": str(len(body)), "Cache-Control": "no-store"}), body)
            return connection.respond(http.HTTPStatus(verdict.status), verdict.message + "\n")
        response = inner(connection, request) if inner is not None else None
        if response is not None and not websocket and head.applies(request.path):
            head.rewrite(response)
        if response is not None and verdict.set_cookie is not None:
            response.headers["Set-Cookie"] = verdict.set_cookie
        return response

    return process_request


def check_port_free(host: str, port: int, option: str) -> None:
    """Raise ConfigError naming ``option`` when ``host:port`` cannot be bound."""
    if port == 0:
        return
    family = socket.AF_INET6 if ":" in host else socket.AF_INET
    with socket.socket(family, socket.SOCK_STREAM) as probe:
        probe.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        try:
            probe.bind((host, port))
        except OSError as exc:
            raise ConfigError(f"cannot serve the page on {host}:{port} ({exc.strerror}); "
                              f"choose another port with {option}") from None


def start_viser(policy: WebPolicy, host: str, port: int, page_head: str = "",
                **kwargs: Any):
    """A started ``viser.ViserServer`` on exactly ``host:port`` whose every request and
    websocket handshake goes through ``policy`` first; ``page_head`` (the app's own HTML,
    never a request's) is put at the start of the page's ``<head>``.

    Raises ConfigError (naming ``--port``) when the port is taken, RuntimeError when this
    viser version could not be guarded.
    """
    import viser
    import viser.infra._infra as infra

    check_port_free(host, port, "--port")
    real = infra.websockets
    guarded: list[bool] = []
    head = _PageHead(page_head)

    def serve(*args: Any, **kw: Any):
        kw["process_request"] = _guarded_process_request(policy, kw.get("process_request"),
                                                         head)
        kw["max_size"] = limits.MAX_VIEWER_MESSAGE_BYTES      # viser asks for 50 MB
        kw["max_queue"] = limits.VIEWER_QUEUE_MESSAGES
        kw["backlog"] = limits.ACCEPT_BATCH  # asyncio takes this many per turn of the loop
        guarded.append(True)
        return _LongQueue(real.asyncio.server.serve(*args, **kw))

    overlay = _Overlay(real, asyncio=_Overlay(real.asyncio,
                                              server=_Overlay(real.asyncio.server, serve=serve)))
    with _START_LOCK:
        infra.websockets = overlay  # type: ignore[assignment]  # the hook: viser's module reference, swapped
        try:
            server = viser.ViserServer(host=host, port=port, **kwargs)
        finally:
            infra.websockets = real
    if not guarded:
        server.stop()
        raise RuntimeError(f"viser {viser.__version__} did not start its server through "
                           "the guarded websockets hook; this viser version is not supported "
                           "(see pyproject.toml)")
    if port != 0 and server.get_port() != port:
        server.stop()
        raise ConfigError(f"cannot serve the page on {host}:{port} (in use); choose another "
                          "port with --port")
    return server
