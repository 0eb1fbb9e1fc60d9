"""The control gate on viser's incoming messages: one filter before any GUI handler.

viser dispatches every message a page sends through its websocket server's
``_handle_incoming_message(client_id, message)`` (viser 1.1.x, pinned), which updates the
widget's state, broadcasts it to the other viewers and then runs our callbacks. Wrapping
that one method puts :class:`ControlGate` before all of it: a message from a viewer without
control never changes a value, never reaches a callback (the calibration wizard's
included, and the viewer's own per-client widgets, which viser dispatches through the
client's connection as well) and never reaches the other viewers; the sender's widget is put back and told
why. Every widget message, the controller's too, must also carry a value the widget
offers (:mod:`app.security.widget_values`: a dropdown's choice, a number in its range, a
boolean for a checkbox, plain text), and nothing but a value: viser would set any other
field a message names. Messages that only report the viewer's own view (its camera,
render and storage replies) pass; viser's share-URL tunnel is refused to everyone (the
robot is never published through a third-party relay).
"""

from __future__ import annotations

from collections.abc import Callable

import viser
from viser import _messages as msg

from app.security.gate import COMMAND, ESTOP, ControlGate
from app.security.widget_values import refusal

VIEW_ONLY = (msg.ViewerCameraMessage, msg.GetRenderResponseMessage,
             msg.LocalStorageGetItemResponseMessage, msg.FileTransferPartAck)
"""Messages that change nothing but the sender's own view."""
NEVER = (msg.ShareUrlRequest, msg.ShareUrlDisconnect)
"""Refused to everyone."""


NEEDS_CONTROL = "needs control"
"""The refusal of a viewer without control (as opposed to a value the widget does not
offer, whose refusal says what was wrong)."""


class ViserGate:
    """server: the viser server; gate: the rule; on_refused(client_id, why): called when a
    viewer's widget message was refused, ``why`` :data:`NEEDS_CONTROL` or what was wrong
    with the value (e.g. to tell it to take control)."""

    def __init__(self, server: viser.ViserServer, gate: ControlGate,
                 on_refused: Callable[[int, str], None] | None = None) -> None:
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
        return self.refusal(client_id, message) is None

    def refusal(self, client_id: int, message: msg.Message) -> str | None:
        """Why ``message`` from viewer ``client_id`` may not reach the app (None: it may)."""
        if isinstance(message, NEVER):
            return "refused to everyone"
        if isinstance(message, VIEW_ONLY):
            return None
        action = COMMAND
        if isinstance(message, msg.GuiUpdateMessage) and list(message.updates) == ["value"]:
            # a press, nothing else: viser would set any other field named in the message
            # on the widget's server-side state
            action = self._actions.get(message.uuid, COMMAND)
        elif isinstance(message, msg.CommandTriggerMessage):
            action = self._actions.get(message.uuid, COMMAND)  # a hotkey (Space: E-STOP)
        if not self.gate.viewer_may(client_id, action):
            return NEEDS_CONTROL
        if isinstance(message, msg.GuiUpdateMessage) and action != ESTOP:
            handle = self._handle(client_id, message.uuid)
            if handle is not None:  # viser ignores a widget it does not know
                return refusal(handle._impl, message.updates)
        return None

    def _handle(self, client_id: int, uuid: str):
        """The widget ``uuid``: the shared GUI's, else viewer ``client_id``'s own."""
        handle = self._server.gui._gui_input_handle_from_uuid.get(uuid)
        client = self._server.get_clients().get(client_id)
        if handle is None and client is not None:
            handle = client.gui._gui_input_handle_from_uuid.get(uuid)
        return handle

    def install(self) -> None:
        """Put the gate in front of the server's message dispatch."""
        interface = self._server._websock_server
        dispatch = interface._handle_incoming_message

        async def gated(client_id, message) -> None:
            why = self.refusal(client_id, message)
            if why is None:
                await dispatch(client_id, message)
                return
            self.refused += 1
            if isinstance(message, msg.GuiUpdateMessage):
                self._put_back(client_id, message)
                if self._on_refused is not None:
                    self._on_refused(client_id, why)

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
        handle = self._handle(client_id, message.uuid)
        if handle is None or client is None:
            return
        current = {name: getattr(handle._impl, name) for name in message.updates
                   if hasattr(handle._impl, name)}
        if current:
            client._websock_connection.queue_message(msg.GuiUpdateMessage(message.uuid,
                                                                          current))
