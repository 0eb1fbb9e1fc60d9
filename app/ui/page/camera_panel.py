"""The camera panel's content: the HUD and honest empty states (what the page waits for
and what to do about it), shared by every viewer (:class:`CameraPanel`); each viewer's own
image and overlay switches are ``app.ui.page.camera_view``; :class:`CameraViewPanel` is the
page's panel of both."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, replace

import cv2
import numpy as np
import viser

from app.geometry.mapper import HandMapper
from app.seam.snapshot import GestureReport, StateSnapshot
from app.security.page_text import md_text
from app.sources import FrameSource, PushSource
from app.teleop.control_arbiter import ControlArbiter
from app.ui.page.camera_overlays import OverlayOptions
from app.ui.page.camera_view import PHONE_WIDTH_PX, CameraState, CameraView
from app.ui.page.hud import Hud
from app.ui.page.overlay_frames import OverlayFrames, encode_jpeg
from app.ui.page.panel import PageSnapshot
from app.ui.page.scene_image import WorkspaceImage

_EMPTY_IMAGE_SIZE = (480, 360)


@dataclass(frozen=True)
class EmptyState:
    """Why there is no live image: ``title`` on the placeholder, ``markdown`` below it."""

    title: str
    markdown: str


def empty_state(snap: StateSnapshot, source: FrameSource, capture_url: str | None
                ) -> EmptyState | None:
    """What to say instead of an image, or None when ``snap`` shows a live frame of
    ``source``. A frame of another source (just switched) or a stalled source counts as
    no image."""
    stalled = any(e.startswith("no frames from") for e in snap.errors)
    live = snap.frame is not None and snap.frame.source == source.name and not stalled
    if live:
        return None
    stats = source.stats
    if isinstance(source, PushSource):
        link = f"[the capture page]({capture_url})" if capture_url else "the capture page"
        return EmptyState("waiting for your camera",
                          f"**Waiting for your camera**: open {link} in a browser with a "
                          "camera (this computer, or a phone on the same network) and allow "
                          "the camera.")
    if stats.status == "reopening" or stats.last_error:
        return EmptyState(f"{source.name}: no frames",
                          f"**{md_text(source.name)} is not delivering frames**: "
                          f"{md_text(stats.last_error or stats.status)}. Check that it "
                          "is connected and not used by another program, or pick another "
                          "source.")
    return EmptyState(f"waiting for {source.name}",
                      f"Waiting for the first frame from **{md_text(source.name)}**…")


def placeholder(title: str, size: tuple[int, int] = _EMPTY_IMAGE_SIZE) -> np.ndarray:
    """A dark RGB image with ``title`` in its middle."""
    w, h = size
    image = np.full((h, w, 3), 32, np.uint8)
    scale = 0.7
    (tw, th), _ = cv2.getTextSize(title, cv2.FONT_HERSHEY_SIMPLEX, scale, 2)
    cv2.putText(image, title, ((w - tw) // 2, (h + th) // 2), cv2.FONT_HERSHEY_SIMPLEX,
                scale, (230, 230, 230), 2, cv2.LINE_AA)
    return image


def qr_html(url: str) -> str:
    """A QR code of ``url`` as inline SVG (for a phone on the same network)."""
    import segno

    svg = segno.make(url, error="m").svg_inline(scale=3, border=2)
    return (f'<div data-testid="hf-qr" style="display:flex;gap:10px;align-items:center">'
            f'{svg}<span style="font-size:12px">Scan with a phone on the same network to '
            f'open the capture page</span></div>')


class CameraPanel:
    """What every viewer's camera view shows (banner, empty state, QR code, the image
    with each viewer's overlays) and the HUD, built in the current GUI container by
    :meth:`add_hud`.

    mapper: the live calibration (overlays map W back into the image).
    size_m: W's width and height [m].
    width_px: width of the image in the docked panel [px].
    """

    def __init__(self, mapper: HandMapper, size_m: tuple[float, float],
                 width_px: int = 640) -> None:
        self.width_px = width_px
        self.frames = OverlayFrames(mapper, size_m)
        self.hud = Hud()
        self.empty: EmptyState | None = None
        self.state = CameraState("", "", "")
        self._placeholders: dict[tuple[str, int], bytes] = {}
        self.hud_html: viser.GuiHtmlHandle | None = None
        self.errors: viser.GuiMarkdownHandle | None = None

    def add_hud(self, gui) -> None:
        """Build the HUD rows and the error lines in ``gui``'s current container."""
        self.hud_html = gui.add_html("")
        self.errors = gui.add_markdown("")

    def placeholder_jpeg(self, width_px: int) -> bytes | None:
        """The empty state's placeholder image, ``width_px`` wide (None while live)."""
        if self.empty is None:
            return None
        key = (self.empty.title, width_px)
        if key not in self._placeholders:  # kept per width: the docked and phone views alternate
            self._placeholders = {k: v for k, v in self._placeholders.items() if k[0] == key[0]}
            self._placeholders[key] = encode_jpeg(placeholder(self.empty.title), width_px)
        return self._placeholders[key]

    def update(self, snap: StateSnapshot, source: FrameSource, capture_url: str | None,
               qr_url: str | None, now_s: float) -> bool:
        """Take in ``snap`` of ``source`` (``state`` and the HUD follow); returns True when
        it has a live frame."""
        banner = ("**DEMO**: a simulated operator drives the robot; choose a camera or the "
                  "browser as the source to use your own hand." if source.is_demo else
                  f"Source: **{md_text(source.name)}**")
        empty = empty_state(snap, source, capture_url)
        qr = qr_url if empty is not None and isinstance(source, PushSource) else None
        if empty != self.empty or banner != self.state.banner:
            self.empty = empty
            self.state = CameraState(banner, "" if empty is None else empty.markdown,
                                     "" if qr is None else qr_html(qr))
        if empty is None:
            self.hud.add(snap)
        if self.hud_html is not None and self.errors is not None:
            shown = snap if empty is None else replace(
                snap, hands=(), gesture=GestureReport(status="no image"), ik=None,
                source=source.name, source_stats=source.stats, latencies_ms={})
            hud = self.hud.html(shown, now_s)
            if self.hud_html.content != hud:
                self.hud_html.content = hud
            errors = "\n".join(f"⚠ **{md_text(e)}**" for e in snap.errors)
            if snap.worker_restarts:
                errors += f"\n\nworker restarts: {snap.worker_restarts}"
            if self.errors.content != errors:
                self.errors.content = errors
        return empty is None


@dataclass(frozen=True)
class CameraLinks:
    """The capture page's address (``capture``) and the QR code's (``qr``), or None."""

    capture: str | None = None
    qr: str | None = None


class ViewerCamera:
    """One viewer's part of the camera panel: its :class:`CameraView` (``view``)."""

    def __init__(self, panel: CameraViewPanel, view: CameraView, client_id: int) -> None:
        self._panel = panel
        self.view = view
        self.client_id = client_id

    def refresh(self, page: PageSnapshot) -> None:
        """The shared switch follows control and the value in force; with a new snapshot,
        the shared state and the frame with this viewer's overlays (else the empty
        state's placeholder), each image drawn and sent only when its page shows it
        (``CameraView.wanted``)."""
        panel, view = self._panel, self.view
        view.allow_shared(panel.arbiter.is_viewer_controller(self.client_id))
        view.image_period_s = panel.image_period_s(self.client_id)
        view.show_scene_image(panel.scene_image.visible)
        if not page.new:
            return
        docked, phone = view.wanted(page.now_s)
        jpeg = panel.image(page.snap, panel.content.width_px, view.options) if docked else None
        phone_jpeg = panel.image(page.snap, PHONE_WIDTH_PX, view.options) if phone else None
        view.show(panel.content.state, jpeg, phone_jpeg, page.now_s)


class CameraViewPanel:
    """The page's camera panel: the shared content (``content``: the HUD, built in the
    current GUI container, and the empty states) and each viewer's docked view, phone
    copy and *Show* switches.

    content: the shared content; arbiter: who holds control (the shared switch);
    show_container: where each viewer's *Show* switches go;
    scene_image: the camera image on W, which the controller's switch shows or hides;
    let: ``let(handle, action)`` of the control gate (the overlays anyone may switch);
    width_px: width of the docked panel [px].
    """

    def __init__(self, content: CameraPanel, arbiter: ControlArbiter, show_container,
                 scene_image: WorkspaceImage, let: Callable[[object, str], None],
                 width_px: int) -> None:
        self.content = content
        self.arbiter = arbiter
        self.scene_image = scene_image
        self.links = CameraLinks()
        self.live = False
        """The newest snapshot shows a live frame of the running source."""
        self._show_container = show_container
        self._let = let
        self._width_px = width_px
        self.image_period_s: Callable[[int], float] = lambda _client_id: 0.0
        """Least time between two images to a viewer (its client id) [s]; the page sets
        it from the viewer's scene quality (``app.ui.page.quality_panel``)."""

    def build(self, client: viser.ClientHandle) -> ViewerCamera:
        """Viewer ``client``'s camera view and *Show* switches."""
        view = CameraView(client, self._show_container, self._width_px,
                          self._scene_image_switched, self._let)
        view.show_scene_image(self.scene_image.visible)
        return ViewerCamera(self, view, client.client_id)

    def _scene_image_switched(self, visible: bool) -> None:
        self.scene_image.set_visible(visible)   # every viewer's switch follows

    def image(self, snap: StateSnapshot, width_px: int, options: OverlayOptions) -> bytes | None:
        """``snap``'s frame ``width_px`` wide with ``options``' overlays while live, else
        the empty state's placeholder (each encoded once a tick for all viewers)."""
        if self.live:
            return self.content.frames.jpeg(snap, options, width_px)
        return self.content.placeholder_jpeg(width_px)

    def refresh(self, page: PageSnapshot) -> None:
        """With a new snapshot: the shared state, the HUD and whether the frame is live."""
        if page.new:
            self.live = self.content.update(page.snap, page.source, self.links.capture,
                                            self.links.qr, page.now_s)
