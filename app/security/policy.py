"""The one decision every request to either port goes through: Host, key, then Origin.

:class:`WebPolicy` is framework-neutral: the viser hook (``viser_guard``) and the HTTP
API's handlers each describe a request as a :class:`RequestFacts` and act on the
:class:`Verdict`.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

from app.security.hosts import KEYLESS_BINDS, HostAllowlist
from app.security.launch_key import KEY_HEADER, LaunchKey
from app.security.origins import OriginPolicy


@dataclass(frozen=True)
class RequestFacts:
    """What the policy looks at: the ``Host``, ``Origin`` and ``Cookie`` headers, the
    ``X-Handsfree-Key`` header, the path with its query, and whether it is a websocket
    handshake (or another state-changing request that must be same-origin)."""

    host: str | None
    origin: str | None
    cookie: str | None
    key_header: str | None
    path: str
    same_origin_required: bool
    repeated: tuple[str, ...] = ()
    """The headers among :data:`SINGLE_HEADERS` the request sent more than once."""

    @classmethod
    def from_headers(cls, get_all: Callable[[str], list[str]], path: str,
                     same_origin_required: bool) -> RequestFacts:
        """The facts of a request whose headers ``get_all(name)`` lists (every value sent
        under ``name``; websockets' ``get_all``, tornado's ``get_list``)."""
        values = {name: get_all(name) for name in (*SINGLE_HEADERS, "Cookie")}
        repeated = tuple(n for n in SINGLE_HEADERS if len(values[n]) > 1)

        def one(name: str) -> str | None:
            return values[name][0] if len(values[name]) == 1 else None

        cookies = values["Cookie"]
        return cls(host=one("Host"), origin=one("Origin"),
                   cookie="; ".join(cookies) if cookies else None,
                   key_header=one(KEY_HEADER), path=path,
                   same_origin_required=same_origin_required, repeated=repeated)


SINGLE_HEADERS = ("Host", "Origin", "Upgrade", KEY_HEADER)
"""Headers a request may carry once: two ``Host`` or two ``Origin`` headers are not one
request's origin (a proxy and the client disagree, or someone probes which one we read)."""


@dataclass(frozen=True)
class Verdict:
    """ok, or the HTTP ``status`` and ``message`` of the refusal; ``key_page``: answer with
    the "needs its key" page; ``set_cookie``: a ``Set-Cookie`` value for the reply."""

    ok: bool
    status: int = 200
    message: str = ""
    key_page: bool = False
    set_cookie: str | None = None


class WebPolicy:
    """hosts: the Host allowlist; origins: the Origin policy; key: the launch key, or None
    when the servers are bound to loopback only."""

    def __init__(self, hosts: HostAllowlist, origins: OriginPolicy,
                 key: LaunchKey | None) -> None:
        self.hosts = hosts
        self.origins = origins
        self.key = key

    @classmethod
    def for_bind(cls, bind_host: str, viewer_port: int, allow_hosts: tuple[str, ...] = (),
                 allow_origins: tuple[str, ...] = ()) -> WebPolicy:
        """The policy of servers bound to ``bind_host``: a launch key unless it is one of
        :data:`KEYLESS_BINDS`."""
        hosts = HostAllowlist(bind_host, allow_hosts)
        key = None if bind_host in KEYLESS_BINDS else LaunchKey(viewer_port)
        return cls(hosts, OriginPolicy(hosts, allow_origins), key)

    def check(self, facts: RequestFacts) -> Verdict:
        """The decision for one request."""
        if facts.repeated:
            return Verdict(False, 400, f"the request sent the {', '.join(facts.repeated)} "
                                       "header more than once; send each once")
        if not self.hosts.allows(facts.host):
            return Verdict(False, 403, self.hosts.refusal(facts.host))
        set_cookie = None
        if self.key is not None:
            query_key = self.key.from_query(facts.path)
            if self.key.matches(query_key):
                set_cookie = self.key.set_cookie_header()
            elif not (self.key.matches(facts.key_header)
                      or self.key.matches(self.key.from_cookie(facts.cookie))):
                return Verdict(False, 403, "this server needs its key: open the URL it "
                                           "printed at start-up (…?key=…)", key_page=True)
        if facts.same_origin_required and not self.origins.allows(facts.origin, facts.host):
            return Verdict(False, 403, self.origins.refusal(facts.origin))
        return Verdict(True, set_cookie=set_cookie)
