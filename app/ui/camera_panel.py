"""The camera panel: the large live image with its overlays, the HUD, and honest empty
states (what the page waits for and what to do about it)."""

from __future__ import annotations

import html
from dataclasses import dataclass, replace

import cv2
import numpy as np
import viser

from app.geometry.mapper import HandMapper
from app.sources import FrameSource, PushSource
from app.teleop.snapshot import GestureReport, StateSnapshot
from app.ui.camera_overlays import OverlayOptions, draw_overlays
from app.ui.hud import Hud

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
                          f"**{html.escape(source.name)} is not delivering frames**: "
                          f"{html.escape(stats.last_error or stats.status)}. Check that it "
                          "is connected and not used by another program, or pick another "
                          "source.")
    return EmptyState(f"waiting for {source.name}",
                      f"Waiting for the first frame from **{html.escape(source.name)}**…")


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


@dataclass
class CameraPanelHandles:
    """GUI handles of the camera panel."""

    banner: viser.GuiMarkdownHandle
    image: viser.GuiImageHandle
    empty: viser.GuiMarkdownHandle
    qr: viser.GuiHtmlHandle


class CameraPanel:
    """Builds the camera view in the current GUI container (the HUD where
    :meth:`add_hud` is called) and refreshes them.

    mapper: the live calibration (overlays map W back into the image).
    size_m: W's width and height [m].
    width_px: width of the image sent to the page [px].
    """

    def __init__(self, server: viser.ViserServer, mapper: HandMapper,
                 size_m: tuple[float, float], width_px: int = 640) -> None:
        self._width = width_px
        self._mapper = mapper
        self._size_m = size_m
        self.options = OverlayOptions()
        self.hud = Hud()
        self.empty: EmptyState | None = None
        gui = server.gui
        self.handles = CameraPanelHandles(
            banner=gui.add_markdown(""),
            image=gui.add_image(placeholder("starting…"), label="camera", format="jpeg",
                                jpeg_quality=75),
            empty=gui.add_markdown("", visible=False),
            qr=gui.add_html("", visible=False),
        )
        self.hud_html: viser.GuiHtmlHandle | None = None
        self.errors: viser.GuiMarkdownHandle | None = None

    def add_hud(self, gui) -> None:
        """Build the HUD rows and the error lines in ``gui``'s current container."""
        self.hud_html = gui.add_html("")
        self.errors = gui.add_markdown("")

    def set_options(self, options: OverlayOptions) -> None:
        """Which overlays to draw from the next frame on."""
        self.options = options

    def update(self, snap: StateSnapshot, source: FrameSource, capture_url: str | None,
               qr_url: str | None, now_s: float) -> bool:
        """Show ``snap`` of ``source``; returns True when it showed a live frame."""
        h = self.handles
        banner = ("**DEMO**: a simulated operator drives the robot; choose a camera or the "
                  "browser as the source to use your own hand." if source.is_demo else
                  f"Source: **{html.escape(source.name)}**")
        if h.banner.content != banner:
            h.banner.content = banner
        empty = empty_state(snap, source, capture_url)
        if empty != self.empty:
            self.empty = empty
            h.empty.content = "" if empty is None else empty.markdown
            h.empty.visible = empty is not None
            qr = qr_url if empty is not None and isinstance(source, PushSource) else None
            h.qr.content = "" if qr is None else qr_html(qr)
            h.qr.visible = qr is not None
            if empty is not None:
                h.image.image = placeholder(empty.title)
        if empty is None:
            self.hud.add(snap)
            image = draw_overlays(snap, self._mapper, self._size_m, self.options)
            if image is not None:
                hh, ww = image.shape[:2]
                if ww != self._width:
                    image = cv2.resize(image, (self._width, int(round(hh * self._width / ww))),
                                       interpolation=cv2.INTER_AREA)
                h.image.image = image[:, :, ::-1]
        if self.hud_html is not None and self.errors is not None:
            shown = snap if empty is None else replace(
                snap, hands=(), gesture=GestureReport(status="no image"), ik=None,
                source=source.name, source_stats=source.stats, latencies_ms={})
            hud = self.hud.html(shown, now_s)
            if self.hud_html.content != hud:
                self.hud_html.content = hud
            errors = "\n".join(f"⚠ **{e}**" for e in snap.errors)
            if snap.worker_restarts:
                errors += f"\n\nworker restarts: {snap.worker_restarts}"
            if self.errors.content != errors:
                self.errors.content = errors
        return empty is None
