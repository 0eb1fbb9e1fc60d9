"""The scene-quality panel: every viewer's probe and choice (``app.ui.page.scene_quality``)
and what the choice asks of the other panels (fewer camera images on the light scene)."""

from __future__ import annotations

import threading
from collections.abc import Callable

import viser

from app.ui.page.light_robot import MeshNode
from app.ui.page.panel import PageSnapshot
from app.ui.page.scene_quality import LIGHT_IMAGE_PERIOD_S, ViewerQuality
from app.ui.page.viewer_layout import HIDDEN_IMAGE_PERIOD_S

FRAME_MARGIN = 1.25
"""Camera images per frame the page draws, at most [1]: a little over one, so every frame
has a new one despite the page's frame rate changing between its reports."""
MIN_IMAGE_HZ = 1.0 / HIDDEN_IMAGE_PERIOD_S
"""Fewest camera images a second to a page however few frames it reports [Hz]: the rate
of a view the page hides (``app.ui.page.viewer_layout``)."""


class QualityPanel:
    """Each viewer's :class:`ViewerQuality`, built in ``container`` (hidden widgets).

    server: the viser server; container: where each viewer's report field and probe go (a tab or folder);
    setting: ``--scene-quality``; full_robot: the robot's full mesh nodes for a viewer
    that draws the full scene over a light shared one (empty: nothing to swap);
    let: ``let(handle, action)`` of the control gate.
    """

    def __init__(self, server: viser.ViserServer, container, setting: str, full_robot: tuple[MeshNode, ...],
                 let: Callable[[object, str], None]) -> None:
        self._server = server
        self._container = container
        self._setting = setting
        self._full_robot = full_robot
        self._let = let
        self._lock = threading.Lock()
        self._parts: dict[int, ViewerQuality] = {}

    def build(self, client: viser.ClientHandle) -> ViewerQuality:
        """Viewer ``client``'s report field, probe and choice."""
        with self._container:
            part = ViewerQuality(client, self._setting, self._full_robot, self._let)
        with self._lock:
            self._parts = {**self._parts, client.client_id: part}
        return part

    def quality(self, client_id: int) -> str:
        """The scene viewer ``client_id`` draws (``full`` or ``light``; ``light`` before
        its part is built)."""
        part = self._parts.get(client_id)
        return "light" if part is None else part.choice.quality

    def image_period_s(self, client_id: int) -> float:
        """Least time between two camera images to viewer ``client_id`` [s]: on the light
        scene ``LIGHT_IMAGE_PERIOD_S``, else 0 (every frame); and no more images than its
        page last said it draws frames (viser shows a message on the page's next animation
        frame: the images between two frames are never seen), with a margin of
        ``FRAME_MARGIN`` and at least ``MIN_IMAGE_HZ``."""
        part = self._parts.get(client_id)
        if part is None:
            return LIGHT_IMAGE_PERIOD_S                    # light until it is built
        choice = part.choice
        period_s = LIGHT_IMAGE_PERIOD_S if choice.quality == "light" else 0.0
        if choice.fps is None:
            return period_s
        return max(period_s, 1.0 / (FRAME_MARGIN * max(choice.fps, MIN_IMAGE_HZ)))

    def shared_image_period_s(self) -> float:
        """Least time between two camera images in the shared 3-D scene (the image on W
        and in the frustum) [s]: every frame while a connected viewer draws the full
        scene, else ``LIGHT_IMAGE_PERIOD_S``."""
        connected = self._server.get_clients()
        return min((self.image_period_s(client_id) for client_id in connected),
                   default=LIGHT_IMAGE_PERIOD_S)

    def refresh(self, page: PageSnapshot) -> None:
        """Forget the viewers that went away."""
        connected = self._server.get_clients()
        if any(client_id not in connected for client_id in self._parts):
            with self._lock:
                self._parts = {k: v for k, v in self._parts.items() if k in connected}
