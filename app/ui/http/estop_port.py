"""The e-stop port: ``POST /api/estop`` served by a process of its own.

This process binds the port (so a busy port is an error at start, and the queue survives a
restart of the server) and starts ``python -m app.security.estop_server`` on it; the two
talk over a socket pair. A thread here (``estop-port``) blocks on that channel and, for
each e-stop the server read, latches it through the session's command rules (the same
``EStop`` the page and the API send, allowed to anyone) and confirms with the settings;
the server answers its client only then. It needs none of the page's or the API's event
loops, so a flood that fills those does not delay it.

If the server process ends while the app runs, the thread latches the e-stop (after any
doubt the robot holds) and starts it again, after :data:`RESTART_BACKOFF_S`. :meth:`stop`
closes the channel, which ends the server; it is killed if it has not ended within 2 s.
"""

from __future__ import annotations

import json
import os
import pickle
import socket
import subprocess
import sys
import threading
from collections.abc import Callable
from pathlib import Path
from typing import Any

import app
from app.security import limits
from app.security.policy import WebPolicy

RESTART_BACKOFF_S = 0.5
"""Wait before the e-stop server is started again after it ended [s]."""

READY_S = 10.0
"""Longest wait for a started e-stop server to say it serves [s]."""

Latch = Callable[[str], dict[str, Any]]
"""Latches the e-stop for ``by`` (who, in words) and returns the settings afterwards."""


def _same_code_env() -> dict[str, str]:
    """This environment with the folder this ``app`` package was imported from first on
    ``PYTHONPATH``, so the server runs the same code as the app."""
    root = str(Path(app.__file__).resolve().parent.parent)
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join(p for p in (root, env.get("PYTHONPATH")) if p)
    return env


class EStopPort:
    """latch: latches the e-stop (``TeleopSession.apply`` with an ``EStop``); policy: the
    Host / key / Origin checks of the app's other ports; host, port: where to listen (0: the
    OS chooses; see :attr:`port`); api_port: the app's API port, named in every answer so
    that a client can tell this app's e-stop port from another's."""

    def __init__(self, latch: Latch, policy: WebPolicy, host: str, port: int,
                 api_port: int) -> None:
        self._latch = latch
        self._api_port = api_port
        self._policy = policy
        self._host, self._port = host, port
        self._listen: socket.socket | None = None
        self._proc: subprocess.Popen[bytes] | None = None
        self._channel: socket.socket | None = None
        self._stopping = threading.Event()
        self._thread: threading.Thread | None = None
        self.latches = 0
        """E-stops latched for the server's clients."""
        self.restarts = 0
        """How often the server process ended and was started again."""
        self.last_exit: str = ""
        """Why the server process last ended, in words ("" while it never did)."""

    @property
    def port(self) -> int:
        """The bound port (valid after :meth:`start`)."""
        return self._port

    @property
    def pid(self) -> int | None:
        """The server process's id, or None when none runs."""
        proc = self._proc
        return None if proc is None or proc.poll() is not None else proc.pid

    def start(self) -> None:
        """Bind, start the server process and the thread that latches for it. Raises
        OSError when the port cannot be bound."""
        family = socket.AF_INET6 if ":" in self._host else socket.AF_INET
        sock = socket.socket(family, socket.SOCK_STREAM)
        try:
            sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
            sock.bind((self._host, self._port))
            sock.listen(limits.ESTOP_BACKLOG)
        except OSError:
            sock.close()
            raise
        self._listen = sock
        self._port = sock.getsockname()[1]
        try:
            self._spawn()
        except OSError:
            sock.close()
            raise
        self._thread = threading.Thread(target=self._serve, name="estop-port", daemon=True)
        self._thread.start()

    def _spawn(self) -> None:
        assert self._listen is not None
        mine, theirs = socket.socketpair()
        fds = (self._listen.fileno(), theirs.fileno())
        proc = subprocess.Popen(
            [sys.executable, "-m", "app.security.estop_server", "--listen-fd", str(fds[0]),
             "--channel-fd", str(fds[1])], stdin=subprocess.PIPE, pass_fds=fds,
            env=_same_code_env())
        theirs.close()
        assert proc.stdin is not None
        try:
            proc.stdin.write(pickle.dumps(self._policy))
            proc.stdin.close()
        except OSError:
            pass                        # it died at once: the channel's end says so
        self._proc, self._channel = proc, mine
        mine.settimeout(READY_S)
        ready = b""
        try:                            # its first line, byte by byte: an e-stop may follow
            while not ready.endswith(b"\n") and len(ready) < 64:
                byte = mine.recv(1)
                if not byte:
                    break
                ready += byte
        except OSError:
            pass
        mine.settimeout(None)
        if ready != b'{"ready": true}\n':
            proc.kill()
            proc.wait()
            raise OSError(f"the e-stop server did not start within {READY_S} s (exit code "
                          f"{proc.poll()}); see its error above")

    def _serve(self) -> None:
        while not self._stopping.is_set():
            self._relay()
            if self._stopping.is_set():
                return
            self._ended()
            if self._stopping.wait(RESTART_BACKOFF_S):
                return
            try:
                self._spawn()
            except OSError as exc:
                self.last_exit += f"; could not start it again ({exc})"
                self._stopping.wait(5.0)
            if self._stopping.is_set():  # stop() came while it started: end it here
                self._end_process()
                return

    def _relay(self) -> None:
        """Latch for each e-stop the server hands over, until the channel ends."""
        channel = self._channel
        assert channel is not None
        inbox = b""
        while True:
            try:
                chunk = channel.recv(65536)
            except OSError:
                chunk = b""
            if not chunk:
                return
            inbox += chunk
            *lines, inbox = inbox.split(b"\n")
            for line in lines:
                seq = json.loads(line)["seq"]
                try:
                    reply = {"seq": seq, "ok": True, "api_port": self._api_port,
                             "settings": self._latch("an HTTP client (e-stop port)")}
                    self.latches += 1
                except Exception as exc:  # noqa: BLE001 - told to the client, never lost
                    reply = {"seq": seq, "ok": False, "error": f"the app could not latch "
                             f"the e-stop ({exc}); stop the robot by other means"}
                try:
                    channel.sendall(json.dumps(reply).encode() + b"\n")
                except OSError:
                    return

    def _ended(self) -> None:
        """The server process ended while the app runs: latch, say why."""
        proc = self._proc
        code = None
        if proc is not None:
            try:
                code = proc.wait(timeout=2.0)
            except subprocess.TimeoutExpired:
                proc.kill()
                code = proc.wait()
        if self._channel is not None:
            self._channel.close()
        self.restarts += 1
        self.last_exit = f"the e-stop port's process ended (exit code {code})"
        try:
            self._latch(f"the app: {self.last_exit}")
        except Exception as exc:  # noqa: BLE001 - said below; the thread must go on
            self.last_exit += f"; latching failed ({exc})"
        print(f"handsfree: {self.last_exit}; the e-stop is latched (Reset to go on) and "
              "the e-stop port restarts", file=sys.stderr, flush=True)

    def _end_process(self) -> None:
        channel, proc = self._channel, self._proc
        if channel is not None:
            try:
                channel.shutdown(socket.SHUT_RDWR)  # the server reads its end: it exits
            except OSError:
                pass
        if proc is not None:
            try:
                proc.wait(timeout=2.0)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait()

    def stop(self) -> None:
        """End the server process and the thread; close the port."""
        self._stopping.set()
        self._end_process()
        if self._thread is not None:
            self._thread.join(timeout=5.0)
        if self._channel is not None:
            self._channel.close()
        if self._listen is not None:
            self._listen.close()
