"""How much one client may make the servers hold or wait for: message sizes, buffered
messages, the listen queues.

viser accepts 50 MB websocket messages and decodes each before any check of ours; eight
viewers sending such messages made the server hold over a gigabyte. The page sends only
small messages (widget values, its camera pose, acknowledgements), so the viewer port
takes at most :data:`MAX_VIEWER_MESSAGE_BYTES` per message (a larger one closes that
connection with 1009 "message too big", read from the frame header, before its payload is
buffered) and buffers at most :data:`VIEWER_QUEUE_MESSAGES` unread messages per
connection. Both ports listen with a queue of :data:`LISTEN_BACKLOG` connections (the
kernel caps it at ``net.core.somaxconn``): with Python's default of 100 (tornado's 128)
a flood of connections filled the queue and an e-stop's own connection waited for the
kernel's SYN retries (1 s, then 3 s …).
"""

from __future__ import annotations

MAX_VIEWER_MESSAGE_BYTES = 256 * 1024
"""Largest websocket message a viewer may send the viser port [bytes]."""

VIEWER_QUEUE_MESSAGES = 4
"""Messages received from one viewer and not yet handled, at most (the high-water mark of
the websockets library's receive buffer)."""

LISTEN_BACKLOG = 4096
"""Connections the kernel may queue before the server accepts them, per port."""
