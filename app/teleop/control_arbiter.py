"""One controller at a time: a token for HTTP clients, a seat for viser viewers.

A client takes control and holds it until it lets go or goes away: a viser viewer when its
websocket closes, an HTTP client when it sends nothing for ``lease_s``. Whoever else is
connected views only, and may ask the controller for control (``request_viewer``; the
controller's page shows who asks). Losing the controller makes the robot hold (the
``on_release`` callback). The reasons of the last few HTTP tokens that lost control are
kept, so a script sending a lost token learns why (:meth:`ControlArbiter.lost_reason`).
"""

from __future__ import annotations

import secrets
import threading
import time
from collections import OrderedDict
from collections.abc import Callable
from dataclasses import dataclass

from app.security.tokens import well_formed

LOST_TOKENS_KEPT = 16
"""How many lost HTTP tokens' reasons are remembered (oldest forgotten first)."""


@dataclass(frozen=True)
class Controller:
    """Who holds control: ``kind`` ``viser`` (a viewer, ``ident`` its client id) or
    ``http`` (``ident`` the token)."""

    kind: str
    ident: str
    since_s: float

    @property
    def label(self) -> str:
        """How the UI names the controller."""
        return f"viewer #{self.ident}" if self.kind == "viser" else "an HTTP client"

    def is_viewer(self, client_id: int | None) -> bool:
        """Whether this is viser viewer ``client_id`` (None: no viewer)."""
        return client_id is not None and self.kind == "viser" and self.ident == str(client_id)


REQUEST_LIFETIME_S = 60.0
"""How long a viewer's request for control is shown to the controller [s]."""


@dataclass(frozen=True)
class ControlRequest:
    """Viewer ``client_id`` asked for control at monotonic time ``since_s`` [s]."""

    client_id: int
    since_s: float


class ControlArbiter:
    """Grants and checks control.

    lease_s: an HTTP controller silent for this long in [s] loses control.
    on_release: called with a reason whenever control is released or lost.
    """

    def __init__(self, lease_s: float, on_release: Callable[[str], None] | None = None) -> None:
        self._lease_s = lease_s
        self._on_release = on_release
        self._lock = threading.Lock()
        self._holder: Controller | None = None
        self._last_seen = 0.0
        self._lost: OrderedDict[str, str] = OrderedDict()
        self._request: ControlRequest | None = None

    @property
    def request(self) -> ControlRequest | None:
        """The viewer asking the controller for control, or None (no request, or it is
        older than ``REQUEST_LIFETIME_S``, or control changed hands since)."""
        with self._lock:
            request = self._request
        if request is None or time.monotonic() - request.since_s > REQUEST_LIFETIME_S:
            return None
        return request

    def request_viewer(self, client_id: int) -> bool:
        """Viewer ``client_id`` asks for control held by someone else: the controller's
        page shows it. False (nothing recorded) when control is free or theirs."""
        self._expire()
        with self._lock:
            if self._holder is None or self._holder.is_viewer(client_id):
                return False
            self._request = ControlRequest(client_id, time.monotonic())
            return True

    @property
    def holder(self) -> Controller | None:
        """The current controller (expired HTTP leases are released first)."""
        self._expire()
        with self._lock:
            return self._holder

    def take_http(self) -> str | None:
        """A new token when control is free, else None."""
        self._expire()
        with self._lock:
            if self._holder is not None:
                return None
            token = secrets.token_urlsafe(24)
            self._request = None
            self._holder = Controller("http", token, time.monotonic())
            self._last_seen = time.monotonic()
            return token

    def take_viewer(self, client_id: int) -> bool:
        """Give control to viser viewer ``client_id`` when free (or already theirs)."""
        self._expire()
        with self._lock:
            if self._holder is not None and not self._holder.is_viewer(client_id):
                return False
            if self._holder is None:
                self._request = None
            self._holder = Controller("viser", str(client_id), time.monotonic())
            return True

    def check_token(self, token: str | None) -> bool:
        """True when ``token`` is the live HTTP controller's; refreshes its lease."""
        self._expire()
        with self._lock:
            if not well_formed(token) or self._holder is None or self._holder.kind != "http":
                return False
            if not secrets.compare_digest(self._holder.ident, token):
                return False
            self._last_seen = time.monotonic()
            return True

    def lost_reason(self, token: str | None) -> str | None:
        """Why ``token`` lost control ("the HTTP controller sent nothing for 5.0 s"), when
        it is one of the last :data:`LOST_TOKENS_KEPT` HTTP tokens that did; else None."""
        self._expire()
        if token is None or not well_formed(token):
            return None
        with self._lock:
            for lost, reason in self._lost.items():
                if secrets.compare_digest(lost, token):
                    return reason
        return None

    def is_viewer_controller(self, client_id: int | None) -> bool:
        """True when viser viewer ``client_id`` holds control."""
        with self._lock:
            return self._holder is not None and self._holder.is_viewer(client_id)

    def release_token(self, token: str | None) -> bool:
        """Release control held by ``token``; False when it did not hold it."""
        if not well_formed(token) or not self.check_token(token):
            return False
        return self._release_if(
            lambda h: h.kind == "http" and secrets.compare_digest(h.ident, token),
            "the HTTP controller released control")

    def release_viewer(self, client_id: int, reason: str) -> None:
        """Release control when viewer ``client_id`` holds it (e.g. it disconnected)."""
        self._release_if(lambda h: h.is_viewer(client_id), reason)

    def _expire(self) -> None:
        self._release_if(lambda h: h.kind == "http"
                         and time.monotonic() - self._last_seen > self._lease_s,
                         f"the HTTP controller sent nothing for {self._lease_s:.1f} s")

    def _release_if(self, holds: Callable[[Controller], bool], reason: str) -> bool:
        """Release control when ``holds(holder)``, checked and done under the lock, so
        a holder that changed meanwhile (or a second caller) is not released again."""
        with self._lock:
            if self._holder is None or not holds(self._holder):
                return False
            if self._holder.kind == "http":
                self._lost[self._holder.ident] = reason
                while len(self._lost) > LOST_TOKENS_KEPT:
                    self._lost.popitem(last=False)
            self._holder = None
            self._request = None
        if self._on_release is not None:
            self._on_release(f"control released: {reason}")
        return True
