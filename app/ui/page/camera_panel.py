"""The camera panel's content: the HUD and honest empty states (what the page waits for
and what to do about it), shared by every viewer; each viewer's own image and overlay
switches are ``app.ui.page.camera_view``."""

from __future__ import annotations

from dataclasses import dataclass, replace

import cv2
import numpy as np
import viser

from app.geometry.mapper import HandMapper
from app.seam.snapshot import GestureReport, StateSnapshot
from app.security.page_text import md_text
from app.sources import FrameSource, PushSource
from app.ui.page.camera_view import CameraState
from app.ui.page.hud import Hud
from app.ui.page.overlay_frames import OverlayFrames, encode_jpeg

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
