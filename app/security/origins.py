"""Which ``Origin`` may open a websocket or send a state-changing request.

A browser sends ``Origin`` with every websocket handshake and cross-site POST; a page on
another site that opens our websocket in the user's browser would otherwise act as that
user. Allowed: the page's own origin (``http://`` + the request's own ``Host``, a Host the
:class:`HostAllowlist` accepts) and the origins given with ``--allow-origin``. Requests
without ``Origin`` come from programs, not from a page in a browser, and are let through
(the Host check and the key still apply).
"""

from __future__ import annotations

from app.security.hosts import HostAllowlist


def normalise_origin(origin: str) -> str:
    """``scheme://host[:port]`` in lower case, without a trailing slash."""
    return origin.strip().lower().rstrip("/")


class OriginPolicy:
    """hosts: the Host allowlist; extra: more origins (``--allow-origin``), each
    ``scheme://host[:port]``."""

    def __init__(self, hosts: HostAllowlist, extra: tuple[str, ...] = ()) -> None:
        self.hosts = hosts
        self.extra = frozenset(normalise_origin(o) for o in extra)

    def allows(self, origin: str | None, host_header: str | None) -> bool:
        """Whether a request from ``origin`` to ``host_header`` is the page's own (or
        allowed); a request without ``Origin`` is allowed."""
        if origin is None:
            return True
        value = normalise_origin(origin)
        if value in self.extra:
            return True
        if not host_header or not self.hosts.allows(host_header):
            return False
        return value in (f"http://{host_header.strip().lower()}",
                         f"https://{host_header.strip().lower()}")

    @staticmethod
    def refusal(origin: str | None) -> str:
        """Why a request from ``origin`` was refused, and what to do."""
        return (f"Origin {origin!r} is not this page's own; a page of another site cannot "
                "use this server (start it with --allow-origin ORIGIN to allow one)")
