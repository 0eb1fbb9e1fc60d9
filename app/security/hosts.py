"""Which names a request's ``Host`` header may carry (the defence against DNS rebinding).

A page on a hostile site can point its own domain name at 127.0.0.1 ("DNS rebinding") and
then talk to this server as if it were same-origin; the ``Host`` header still names the
hostile domain. So only these are served: the loopback names, IP literals that are
loopback or the bind address (any IP literal when bound to every interface: a rebinding
needs a name, never an address), and the names given with ``--allow-host``.
"""

from __future__ import annotations

import ipaddress

LOOPBACK_NAMES = frozenset({"localhost", "localhost.localdomain", "ip6-localhost"})
KEYLESS_BINDS = frozenset({"127.0.0.1", "::1", "localhost"})
"""The binds served without a launch key: the default loopback addresses. Any other bind
needs the key, other 127.0.0.0/8 addresses included (one rule, and a test can exercise the
key on 127.0.0.2 without a network)."""
WILDCARD_BINDS = frozenset({"", "0.0.0.0", "::"})


def split_host(host_header: str) -> str:
    """The name or address of a ``Host`` header, without the port, lower case
    (``[::1]:8080`` → ``::1``)."""
    host = host_header.strip().lower()
    if host.startswith("["):
        return host[1:host.find("]")] if "]" in host else host
    if host.count(":") == 1:
        host = host.split(":", 1)[0]
    return host.rstrip(".")


def is_loopback(host: str) -> bool:
    """Whether a bind address or host name is this machine only (127.0.0.0/8, ::1,
    localhost)."""
    name = split_host(host) if host else host
    if name in LOOPBACK_NAMES:
        return True
    try:
        return ipaddress.ip_address(name).is_loopback
    except ValueError:
        return False


class HostAllowlist:
    """The ``Host`` names served.

    bind_host: the address the servers listen on.
    extra: more names (``--allow-host``), e.g. the machine's DNS name for a LAN bind.
    """

    def __init__(self, bind_host: str, extra: tuple[str, ...] = ()) -> None:
        self.bind_host = bind_host
        self.names = frozenset(split_host(n) for n in extra) | LOOPBACK_NAMES
        self._any_address = bind_host in WILDCARD_BINDS

    def allows(self, host_header: str | None) -> bool:
        """Whether a request with this ``Host`` header may be served (none: refused)."""
        if not host_header:
            return False
        host = split_host(host_header)
        if host in self.names:
            return True
        try:
            address = ipaddress.ip_address(host)
        except ValueError:
            return False
        return self._any_address or address.is_loopback or host == split_host(self.bind_host)

    def refusal(self, host_header: str | None) -> str:
        """Why a request with this ``Host`` was refused, and what to do."""
        return (f"Host {host_header!r} is not served here (a guard against DNS rebinding); "
                "open the page by the address the server printed, or start it with "
                "--allow-host NAME")
