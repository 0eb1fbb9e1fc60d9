"""The control gate on viser's incoming messages: one filter before any GUI handler.

viser dispatches every message a page sends through its websocket server's
``_handle_incoming_message(client_id, message)`` (viser 1.1.x, pinned), which updates the
widget's state, broadcasts it to the other viewers and then runs our callbacks. Wrapping
that one method puts :class:`ControlGate` before all of it: a message from a viewer without
control never changes a value, never reaches a callback (the calibration wizard's
included, and the viewer's own per-client widgets, which viser dispatches through the
client's connection as well) and never reaches the other viewers; the sender's widget is put back and told
why. Messages that only report the viewer's own view (its camera, render and storage
replies) pass; viser's share-URL tunnel is refused to everyone (the robot is never
published through a third-party relay).
"""

from __future__ import annotations

from collections.abc import Callable

import viser
from viser import _messages as msg

from app.security.gate import COMMAND, ControlGate

VIEW_ONLY = (msg.ViewerCameraMessage, msg.GetRenderResponseMessage,
             msg.LocalStorageGetItemResponseMessage, msg.FileTransferPartAck)
"""Messages that change nothing but the sender's own view."""
NEVER = (msg.ShareUrlRequest, msg.ShareUrlDisconnect)
"""Refused to everyone."""


class ViserGate:
    """server: the viser server; gate: the rule; on_refused(client_id): called when a
    viewer's action was refused (e.g. to tell it to take control)."""

    def __init__(self, server: viser.ViserServer, gate: ControlGate,
                 on_refused: Callable[[int], None] | None = None) -> None:
        self._server = server
        self.gate = gate
        self._on_refused = on_refused
        self._actions: dict[str, str] = {}
        self.refused = 0

    def let(self, handle, action: str) -> None:
        """Presses of ``handle`` (a widget, or a command-palette command with its hotkey)
        are ``action`` (e.g. the E-STOP button is ``estop``)."""
        self._actions[handle._impl.uuid] = action

    def admits(self, client_id: int, message: msg.Message) -> bool:
        """Whether ``message`` from viewer ``client_id`` may reach the app."""
        if isinstance(message, NEVER):
            return False
        if isinstance(message, VIEW_ONLY):
            return True
        action = COMMAND
        if isinstance(message, msg.GuiUpdateMessage) and list(message.updates) == ["value"]:
            # a press, nothing else: viser would set any other field named in the message
            # on the widget's server-side state
            action = self._actions.get(message.uuid, COMMAND)
        elif isinstance(message, msg.CommandTriggerMessage):
            action = self._actions.get(message.uuid, COMMAND)  # a hotkey (Space: E-STOP)
        return self.gate.viewer_may(client_id, action)

    def install(self) -> None:
        """Put the gate in front of the server's message dispatch."""
        interface = self._server._websock_server
        dispatch = interface._handle_incoming_message

        async def gated(client_id, message) -> None:
            if self.admits(client_id, message):
                await dispatch(client_id, message)
                return
            self.refused += 1
            if isinstance(message, msg.GuiUpdateMessage):
                self._put_back(client_id, message)
                if self._on_refused is not None:
                    self._on_refused(client_id)

        interface._handle_incoming_message = gated  # type: ignore[method-assign]  # the hook into viser

        def gate_client(connection) -> None:
            # viser also dispatches each message to the sending client's own handlers (its
            # per-client GUI: the operator page's safety bar and controls); gate those too,
            # before the connection reads its first message
            own = connection._handle_incoming_message

            async def gated_own(client_id, message) -> None:
                if self.admits(client_id, message):
                    await own(client_id, message)

            connection._handle_incoming_message = gated_own

        interface._client_connect_cb.insert(0, gate_client)

    def _put_back(self, client_id: int, message: msg.GuiUpdateMessage) -> None:
        """Send the refused widget's values in force back to its sender."""
        client = self._server.get_clients().get(client_id)
        handle = self._server.gui._gui_input_handle_from_uuid.get(message.uuid)
        if handle is None and client is not None:  # a widget of that viewer's own GUI
            handle = client.gui._gui_input_handle_from_uuid.get(message.uuid)
        if handle is None or client is None:
            return
        current = {name: getattr(handle._impl, name) for name in message.updates
                   if hasattr(handle._impl, name)}
        if current:
            client._websock_connection.queue_message(msg.GuiUpdateMessage(message.uuid,
                                                                          current))
