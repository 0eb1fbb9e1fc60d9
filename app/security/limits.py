"""How much one client may make the servers hold or wait for: message sizes, buffered
messages, the listen queues.

viser accepts 50 MB websocket messages and decodes each before any check of ours; eight
viewers sending such messages made the server hold over a gigabyte. The page sends only
small messages (widget values, its camera pose, acknowledgements), so the viewer port
takes at most :data:`MAX_VIEWER_MESSAGE_BYTES` per message (a larger one closes that
connection with 1009 "message too big", read from the frame header, before its payload is
buffered) and buffers at most :data:`VIEWER_QUEUE_MESSAGES` unread messages per
connection. Under a flood of connections the viewer port's event loop takes
:data:`ACCEPT_BATCH` connections per turn (asyncio's 100 let a flood run a hundred
handshakes before the loop read a viewer's E-STOP again) from a queue of
:data:`LISTEN_BACKLOG` (capped by ``net.core.somaxconn``). The API keeps tornado's 128
(:data:`API_BACKLOG`). The e-stop port (``app/security/estop_server.py``, a process of
its own) has its own bounds, ``ESTOP_*``. ``handsfree bench flood`` measures them all
against the old defaults.
"""

from __future__ import annotations

MAX_VIEWER_MESSAGE_BYTES = 256 * 1024
"""Largest websocket message a viewer may send the viser port [bytes]."""

VIEWER_QUEUE_MESSAGES = 4
"""Messages received from one viewer and not yet handled, at most (the high-water mark of
the websockets library's receive buffer)."""

LISTEN_BACKLOG = 4096
"""Connections the kernel may queue before the server accepts them, per port."""

API_BACKLOG = 128
"""The HTTP API's listen queue (tornado's default, which it accepts 128 at a time from):
under a flood of connections a longer queue only made the e-stop's own connection wait
behind more dead ones (``handsfree bench flood``)."""

ACCEPT_BATCH = 16
"""Connections the viewer port's event loop accepts in one turn (asyncio's default is
100, taken from ``backlog``); between turns it reads the open websockets, an E-STOP
included."""

ESTOP_BACKLOG = 4096
"""The e-stop port's listen queue (capped by ``net.core.somaxconn``): its process does
nothing but accept and read, so a long queue empties fast and no SYN is dropped."""

ESTOP_ACCEPT_BATCH = 64
"""Connections the e-stop process accepts before it reads the open ones again."""

ESTOP_PER_PEER = 64
"""Connections one peer address may hold open on the e-stop port without a whole request;
one more closes that peer's oldest."""

ESTOP_CONNECTIONS = 512
"""Connections the e-stop port holds in all; one more closes the oldest of the peer that
holds the most."""

ESTOP_READ_TIMEOUT_S = 2.0
"""How long the e-stop port waits for a connection's whole request [s]."""

ESTOP_CONFIRM_S = 1.0
"""How long the e-stop port waits for the app to confirm the latch before it answers 503
[s]."""

ESTOP_REQUEST_BYTES = 8192
"""Largest request line and headers the e-stop port reads [bytes]."""

ESTOP_BODY_BYTES = 1024
"""Largest e-stop body [bytes] (``{"estop": true}`` or none)."""
