"""Keeping the control lease alive from a background thread, and noticing its loss.

The server releases an HTTP controller that sends nothing for its lease (5 s by default;
``POST /api/control`` says how long). :class:`LeaseKeeper` asks ``GET /api/control`` with
the token every quarter lease; the first refusal (or a whole lease without an answer)
marks control lost with the server's reason and calls ``on_lost`` once.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable

from app.client.errors import ClientError
from app.client.transport import Transport
from app.errors import ConfigError


class LeaseKeeper:
    """Renews ``token``'s lease of ``lease_s`` [s] until :meth:`stop` or its loss.

    on_lost: called once with the reason when control is lost (from this thread, or from
        the caller of :meth:`mark_lost`).
    """

    def __init__(self, transport: Transport, token: str, lease_s: float,
                 on_lost: Callable[[str], None]) -> None:
        if not lease_s > 0:
            raise ConfigError(f"the server's lease must be > 0 s, got {lease_s}")
        self.token = token
        self.lease_s = float(lease_s)
        self.period_s = self.lease_s / 4.0
        self._transport = transport
        self._on_lost = on_lost
        self._stop = threading.Event()
        self._lock = threading.Lock()
        self._lost: str | None = None
        self._thread = threading.Thread(target=self._run, name="handsfree-lease", daemon=True)
        self._thread.start()

    @property
    def lost(self) -> str | None:
        """Why control was lost, or None while it is held."""
        with self._lock:
            return self._lost

    def mark_lost(self, reason: str) -> None:
        """Record the loss (also when a request learnt it first); ``on_lost`` runs once."""
        with self._lock:
            if self._lost is not None:
                return
            self._lost = reason
        self._stop.set()
        self._on_lost(reason)

    def stop(self) -> None:
        """Stop renewing (the caller releases control or has lost it)."""
        self._stop.set()
        if self._thread is not threading.current_thread():
            self._thread.join(timeout=self._transport.timeout_s + 1.0)

    def _run(self) -> None:
        last_ok = time.monotonic()
        while not self._stop.wait(self.period_s):
            try:
                status, body = self._transport.request("GET", "/api/control", token=self.token)
            except ClientError as exc:
                if time.monotonic() - last_ok > self.lease_s:
                    self.mark_lost(f"the server did not answer for {self.lease_s:.1f} s "
                                   f"({exc})")
                continue
            if status == 200 and body.get("held"):
                last_ok = time.monotonic()
            elif not self._stop.is_set():
                self.mark_lost(str(body.get("control_lost") or body.get("error")
                                   or f"HTTP {status}"))
