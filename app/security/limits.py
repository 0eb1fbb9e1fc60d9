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
(:data:`API_BACKLOG`). ``handsfree bench flood`` measures both against the old defaults.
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
