"""The connected viewers and their parts: every viser client gets its own part of each
panel (its safety bar, camera view, controls, Record and Scene folders, veil).

Built when the viewer connects, all panels in page order, dropped when it goes; the UI
thread refreshes the panels and then every viewer's parts from the same
:class:`~app.ui.page.panel.PageSnapshot` (:meth:`Viewers.refresh`).
"""

from __future__ import annotations

import threading
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import TypeVar

import viser

from app.ui.page.camera_panel import ViewerCamera
from app.ui.page.camera_view import CameraView
from app.ui.page.controls_panel import ControlsPanel
from app.ui.page.panel import PageSnapshot, Panel, ViewerPart
from app.ui.page.safety_bar import SafetyBar

PartT = TypeVar("PartT")


@dataclass(frozen=True)
class Viewer:
    """One viewer's parts, in page order."""

    client_id: int
    parts: tuple[ViewerPart, ...]

    def part(self, kind: type[PartT]) -> PartT:
        """This viewer's part of type ``kind`` (raises LookupError when it has none)."""
        for part in self.parts:
            if isinstance(part, kind):
                return part
        raise LookupError(f"viewer #{self.client_id} has no {kind.__name__}")

    @property
    def bar(self) -> SafetyBar:
        """Its safety bar."""
        return self.part(SafetyBar)

    @property
    def controls(self) -> ControlsPanel:
        """Its controls."""
        return self.part(ControlsPanel)

    @property
    def camera(self) -> CameraView:
        """Its camera view."""
        return self.part(ViewerCamera).view


class Viewers:
    """The connected viewers' parts of ``panels`` (in page order) on ``server``; nothing is
    built before :meth:`open`."""

    def __init__(self, server: viser.ViserServer, panels: Sequence[Panel]) -> None:
        self._server = server
        self._panels = tuple(panels)
        self._lock = threading.Lock()
        self._viewers: dict[int, Viewer] = {}
        self._building: set[int] = set()

    def open(self) -> None:
        """Build every viewer's parts, for those connected now and those to come."""
        self._server.on_client_connect(self._connect)
        self._server.on_client_disconnect(self._disconnect)
        for client in self._server.get_clients().values():
            self._connect(client)

    def _connect(self, client: viser.ClientHandle) -> None:
        with self._lock:
            if client.client_id in self._viewers or client.client_id in self._building:
                return
            self._building.add(client.client_id)
        parts: list[ViewerPart] = []
        try:
            for panel in self._panels:
                part = panel.build(client)
                if part is not None:
                    parts.append(part)
        except RuntimeError:
            if client.client_id in self._server.get_clients():
                raise
            return  # it went away meanwhile
        finally:
            with self._lock:
                self._building.discard(client.client_id)
        if client.client_id in self._server.get_clients():
            with self._lock:
                self._viewers[client.client_id] = Viewer(client.client_id, tuple(parts))

    def _disconnect(self, client: viser.ClientHandle) -> None:
        with self._lock:
            self._viewers.pop(client.client_id, None)

    def get(self, client_id: int) -> Viewer | None:
        """The viewer ``client_id``'s parts once all are built, or None."""
        with self._lock:
            return self._viewers.get(client_id)

    def refresh(self, page: PageSnapshot) -> None:
        """Every panel's shared state from ``page``, in page order, then every viewer's
        parts, in the same order."""
        for panel in self._panels:
            panel.refresh(page)
        def show(viewer: Viewer) -> None:
            for part in viewer.parts:
                part.refresh(page)
        self._each(show)

    def _each(self, action: Callable[[Viewer], None]) -> None:
        """Run ``action`` on every connected viewer; a viewer that went away meanwhile
        (its widgets already removed by viser) is dropped."""
        connected = self._server.get_clients()
        with self._lock:
            viewers = list(self._viewers.items())
        for client_id, viewer in viewers:
            if client_id not in connected:
                continue
            try:
                action(viewer)
            except RuntimeError:
                if client_id in self._server.get_clients():
                    raise
                with self._lock:
                    self._viewers.pop(client_id, None)
