"""The e-stop port's server: a process of its own that answers ``POST /api/estop`` and
nothing else, so that a flood of connections to the page or the API cannot starve it.

The app's page and API share one Python process (one GIL, two event loops); a client that
opens connections faster than those loops accept them fills their listen queues, and an
e-stop's connection then waits behind the flood or its SYN is dropped and retried a second
later. This server runs in a child process (``python -m app.security.estop_server``,
started by ``app/ui/http/estop_port.py``) on a listening socket the app bound and passed
down, with one thread, one ``epoll`` and no work but this:

- accept up to :data:`~app.security.limits.ESTOP_ACCEPT_BATCH` connections a turn from a
  queue of :data:`~app.security.limits.ESTOP_BACKLOG`, reading each at once (a real
  e-stop's request is already there when its connection is accepted);
- hold at most :data:`~app.security.limits.ESTOP_PER_PEER` unanswered connections per peer
  address and :data:`~app.security.limits.ESTOP_CONNECTIONS` in all (over either, that
  peer's oldest connection that has not sent a whole request is closed), each for at most
  :data:`~app.security.limits.ESTOP_READ_TIMEOUT_S` before its whole request is in;
- check Host, launch key and Origin with the app's own :class:`WebPolicy`; a body, if any,
  must be a small JSON object sent as ``application/json``;
- hand the e-stop to the app over the channel (one JSON line ``{"seq": N}``) and answer
  only when the app confirms the latch (``{"seq": N, "ok": true, "settings": {...},
  "api_port": P}``, P naming the app's API port), or
  with 503 and the reason after :data:`~app.security.limits.ESTOP_CONFIRM_S`.

The channel's end (the app stopped or died) ends this process.
"""

from __future__ import annotations

import argparse
import json
import pickle
import selectors
import signal
import socket
import sys
import time
from dataclasses import dataclass, field

from app.errors import InvalidInputError
from app.security import limits
from app.security.json_body import parse_json_body
from app.security.policy import RequestFacts, WebPolicy

PATH = "/api/estop"
"""The one route this port answers (``POST``)."""

_REASONS = {200: "OK", 400: "Bad Request", 403: "Forbidden", 404: "Not Found",
            405: "Method Not Allowed", 408: "Request Timeout", 413: "Content Too Large",
            415: "Unsupported Media Type", 503: "Service Unavailable"}


class Refusal(Exception):
    """A request answered with ``status`` and ``message`` (never handed to the app)."""

    def __init__(self, status: int, message: str) -> None:
        super().__init__(message)
        self.status = status


@dataclass(frozen=True)
class Request:
    """One parsed request: method, path (with its query), headers as (name, value) with
    names in lower case, and the body."""

    method: str
    path: str
    headers: tuple[tuple[str, str], ...]
    body: bytes

    def get_all(self, name: str) -> list[str]:
        key = name.lower()
        return [v for n, v in self.headers if n == key]


def parse_request(data: bytes) -> Request | None:
    """The request in ``data``, or None while it is incomplete. Raises :class:`Refusal`
    for one that is too large or malformed."""
    end = data.find(b"\r\n\r\n")
    if end < 0:
        if len(data) > limits.ESTOP_REQUEST_BYTES:
            raise Refusal(413, f"request headers over {limits.ESTOP_REQUEST_BYTES} bytes")
        return None
    try:
        lines = data[:end].decode("latin-1").split("\r\n")
        method, path, version = lines[0].split(" ")
    except ValueError:
        raise Refusal(400, "malformed request line") from None
    if not version.startswith("HTTP/1."):
        raise Refusal(400, f"unsupported protocol {version!r}")
    headers = []
    for line in lines[1:]:
        name, sep, value = line.partition(":")
        if not sep or not name or name != name.strip():
            raise Refusal(400, "malformed header line")
        headers.append((name.lower(), value.strip()))
    request = Request(method, path, tuple(headers), b"")
    if request.get_all("transfer-encoding"):
        raise Refusal(400, "send the body with Content-Length, not chunked")
    lengths = request.get_all("content-length")
    try:
        length = int(lengths[0]) if len(lengths) == 1 else 0 if not lengths else -1
    except ValueError:
        length = -1
    if length < 0:
        raise Refusal(400, "malformed Content-Length")
    if length > limits.ESTOP_BODY_BYTES:
        raise Refusal(413, f"an e-stop body is at most {limits.ESTOP_BODY_BYTES} bytes")
    body = data[end + 4:]
    if len(body) < length:
        return None
    return Request(method, path, request.headers, body[:length])


def check_request(request: Request, policy: WebPolicy) -> None:
    """Raise :class:`Refusal` unless ``request`` is an e-stop the app's policy lets in."""
    verdict = policy.check(RequestFacts.from_headers(request.get_all, request.path,
                                                     same_origin_required=True))
    if not verdict.ok:
        raise Refusal(verdict.status, verdict.message)
    if request.path.split("?")[0] != PATH:
        raise Refusal(404, f"this port answers only POST {PATH} (the e-stop); the rest of "
                           "the API is on the API port (docs/api.md)")
    if request.method != "POST":
        raise Refusal(405, f"the e-stop is POST {PATH}")
    if request.body:
        content_type = (request.get_all("content-type") or [""])[0].split(";")[0].strip()
        if content_type.lower() != "application/json":
            raise Refusal(415, "send no body, or a JSON object as 'Content-Type: "
                               f"application/json' (got {content_type or 'none'!r})")
        try:
            value = parse_json_body(request.body, max_bytes=limits.ESTOP_BODY_BYTES)
        except InvalidInputError as exc:
            raise Refusal(400, str(exc)) from None
        if not isinstance(value, dict) or value.get("estop", True) is not True:
            raise Refusal(400, 'the body, if any, is a JSON object such as {"estop": true}')


def response(status: int, body: str) -> bytes:
    """A whole HTTP/1.1 answer with a JSON ``body``; the connection closes after it."""
    data = body.encode()
    return (f"HTTP/1.1 {status} {_REASONS.get(status, 'Error')}\r\n"
            "Content-Type: application/json\r\nCache-Control: no-store\r\n"
            f"Content-Length: {len(data)}\r\nConnection: close\r\n\r\n").encode() + data


@dataclass
class _Conn:
    sock: socket.socket
    peer: str
    opened_s: float
    data: bytes = b""
    seq: int | None = None  # handed to the app, waiting for its confirmation
    deadline_s: float = field(default=0.0)
    reading: bool = True    # registered with the selector


class EStopServer:
    """The loop of the e-stop process. listen: the bound, listening socket; channel: the
    app's end of the latch channel; policy: the app's Host / key / Origin checks."""

    def __init__(self, listen: socket.socket, channel: socket.socket,
                 policy: WebPolicy) -> None:
        self._listen, self._channel, self._policy = listen, channel, policy
        listen.setblocking(False)
        channel.setblocking(False)
        self._sel = selectors.DefaultSelector()
        self._sel.register(listen, selectors.EVENT_READ)
        self._sel.register(channel, selectors.EVENT_READ)
        self._conns: dict[int, _Conn] = {}   # in the order they were accepted
        self._waiting: dict[int, _Conn] = {}  # by seq
        self._seq = 0
        self._inbox = b""
        self._running = True

    def run(self) -> None:
        """Tell the app it is ready, then serve until the channel ends."""
        self._channel.sendall(b'{"ready": true}\n')
        while self._running:
            for key, _ in self._sel.select(self._timeout()):
                if key.fileobj is self._listen:
                    self._accept()
                elif key.fileobj is self._channel:
                    self._from_app()
                else:
                    conn = self._conns.get(key.fd)
                    if conn is not None:
                        self._read(conn)
            self._expire(time.monotonic())
        for conn in list(self._conns.values()):
            self._close(conn)

    def _timeout(self) -> float:
        if not self._conns:
            return 1.0
        soonest = min(c.deadline_s for c in self._conns.values())
        return min(1.0, max(0.0, soonest - time.monotonic()))

    def _accept(self) -> None:
        for _ in range(limits.ESTOP_ACCEPT_BATCH):
            try:
                sock, addr = self._listen.accept()
            except (BlockingIOError, InterruptedError):
                return
            except OSError:     # out of descriptors, a connection reset in the queue
                return
            sock.setblocking(False)
            now = time.monotonic()
            conn = _Conn(sock, str(addr[0]), now, deadline_s=now + limits.ESTOP_READ_TIMEOUT_S)
            self._make_room(conn.peer)
            self._conns[sock.fileno()] = conn
            self._sel.register(sock, selectors.EVENT_READ)
            self._read(conn)

    def _make_room(self, peer: str) -> None:
        """Close the oldest unanswered connection of ``peer`` while it holds
        :data:`ESTOP_PER_PEER`, and of the peer holding most while all hold
        :data:`ESTOP_CONNECTIONS`; connections the app is latching for stay."""
        def reading(of: str | None) -> list[_Conn]:
            return [c for c in self._conns.values() if c.seq is None
                    and (of is None or c.peer == of)]

        mine = reading(peer)
        if len(mine) >= limits.ESTOP_PER_PEER:
            self._close(mine[0])
        if len(self._conns) >= limits.ESTOP_CONNECTIONS:
            held = reading(None)
            if held:
                counts: dict[str, int] = {}
                for c in held:
                    counts[c.peer] = counts.get(c.peer, 0) + 1
                biggest = max(counts, key=counts.__getitem__)
                self._close(next(c for c in held if c.peer == biggest))

    def _read(self, conn: _Conn) -> None:
        try:
            chunk = conn.sock.recv(limits.ESTOP_REQUEST_BYTES + limits.ESTOP_BODY_BYTES)
        except (BlockingIOError, InterruptedError):
            return
        except OSError:
            self._close(conn)
            return
        if not chunk and conn.seq is not None:
            self._sel.unregister(conn.sock)  # it stopped sending: the answer still goes out
            conn.reading = False
            return
        if not chunk:
            self._close(conn)
            return
        if conn.seq is not None:
            return                      # more bytes after a whole request: ignored
        conn.data += chunk
        try:
            request = parse_request(conn.data)
            if request is None:
                return
            check_request(request, self._policy)
        except Refusal as refusal:
            self._answer(conn, refusal.status, json.dumps({"error": str(refusal)}))
            return
        self._seq += 1
        conn.seq = self._seq
        conn.deadline_s = time.monotonic() + limits.ESTOP_CONFIRM_S
        self._waiting[conn.seq] = conn
        try:
            self._channel.sendall(json.dumps({"seq": conn.seq, "peer": conn.peer}).encode()
                                  + b"\n")
        except OSError:
            self._running = False
            self._answer(conn, 503, json.dumps({"error": "the app is gone; the e-stop "
                                                         "could not be latched"}))

    def _from_app(self) -> None:
        try:
            chunk = self._channel.recv(65536)
        except (BlockingIOError, InterruptedError):
            return
        except OSError:
            chunk = b""
        if not chunk:
            self._running = False
            return
        self._inbox += chunk
        *lines, self._inbox = self._inbox.split(b"\n")
        for line in lines:
            reply = json.loads(line)
            conn = self._waiting.pop(int(reply["seq"]), None)
            if conn is None:
                continue
            if reply.get("ok"):
                self._answer(conn, 200, json.dumps({"ok": True, "estop": True,
                                                    "settings": reply["settings"],
                                                    "api_port": reply["api_port"]}))
            else:
                self._answer(conn, 503, json.dumps({"error": str(reply.get("error"))}))

    def _expire(self, now: float) -> None:
        for conn in [c for c in self._conns.values() if c.deadline_s <= now]:
            if conn.seq is None:
                self._answer(conn, 408, json.dumps({
                    "error": f"no whole request within {limits.ESTOP_READ_TIMEOUT_S} s"}))
            else:
                self._waiting.pop(conn.seq, None)
                self._answer(conn, 503, json.dumps({
                    "error": f"the app did not confirm the e-stop within "
                             f"{limits.ESTOP_CONFIRM_S} s; it latches it when it can, but "
                             "stop the robot by other means now"}))

    def _answer(self, conn: _Conn, status: int, body: str) -> None:
        try:
            conn.sock.send(response(status, body))
        except OSError:
            pass                        # the client left; nothing to tell it
        self._close(conn)

    def _close(self, conn: _Conn) -> None:
        if self._conns.pop(conn.sock.fileno(), None) is not None and conn.reading:
            self._sel.unregister(conn.sock)
        if conn.seq is not None:
            self._waiting.pop(conn.seq, None)
        conn.sock.close()


def main(argv: list[str]) -> int:
    """``--listen-fd N --channel-fd M``; the pickled :class:`WebPolicy` on stdin."""
    parser = argparse.ArgumentParser(prog="python -m app.security.estop_server")
    parser.add_argument("--listen-fd", type=int, required=True)
    parser.add_argument("--channel-fd", type=int, required=True)
    args = parser.parse_args(argv)
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl-C stops the app, which stops this
    policy = pickle.loads(sys.stdin.buffer.read())  # the parent's own object, over a pipe
    if not isinstance(policy, WebPolicy):
        raise SystemExit("the e-stop server expects the app's WebPolicy on stdin")
    listen = socket.socket(fileno=args.listen_fd)
    channel = socket.socket(fileno=args.channel_fd)
    EStopServer(listen, channel, policy).run()
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
