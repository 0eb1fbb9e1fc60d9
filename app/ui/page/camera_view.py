"""One viewer's camera view: its own image, its own overlay switches.

Each viewer (viser's per-client GUI, ``client.gui``) gets

- a panel docked left of the 3-D view (the large camera image, the banner, the empty
  state and its QR code), which viser's phone layout folds to a bar at the foot of the
  bottom sheet;
- a phone copy of the image right under the safety bar (GUI order ``PHONE_ORDER``),
  shown only below viser's phone breakpoint (a scoped ``<style>``), so on a phone the
  camera and E-STOP are both in view without scrolling; each image is sent only to the
  pages that show it, as judged from the size of the page's 3-D view
  (:mod:`app.ui.page.viewer_layout`), the CSS rule staying the safety net;
- the *Show* switches: its own overlays (skeleton, W outline, target, tool, ring,
  legend), which change nothing but this viewer's image, so every viewer may use them;
  and *Camera image on W (3-D)*, which everyone sees, so only the controller may.

The images come pre-encoded (:class:`app.ui.page.overlay_frames.OverlayFrames`), shared by
every viewer with the same overlay set.
"""

from __future__ import annotations

import base64
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import viser

from app.security.gate import VIEW
from app.ui.page.camera_overlays import OverlayOptions
from app.ui.page.safety_bar import BAR_ORDER
from app.ui.page.viewer_layout import HIDDEN_IMAGE_PERIOD_S, Layout, layout_of

OVERLAYS = (("skeleton", "Hand skeleton"), ("workspace", "Workspace outline (W)"),
            ("target", "Target"), ("tool", "Robot tool on the table"),
            ("ring", "Pick ring (N frames)"), ("legend", "Gesture legend"))
PHONE_ORDER = BAR_ORDER + 4
"""GUI order of the phone copy: right below the safety bar, above the tabs."""
PHONE_WIDTH_PX = 320
"""Width of the phone copy [px], its box's widest (the sheet spans the phone's width, so
the box stays 4:3 and short enough to leave the 3-D view above the sheet)."""
_PHONE_STYLE = ("<style>@media (min-width: 36.01em){[data-testid=hf-phone-camera]"
                "{display:none !important;}}</style>")
"""Hides the phone copy above viser's phone breakpoint (Mantine ``xs``, 36 em)."""
_BLANK = np.full((12, 16, 3), 32, np.uint8)


@dataclass(frozen=True)
class CameraState:
    """What every viewer's camera view shows apart from the image.

    banner: markdown above the image (the source, or DEMO).
    empty: markdown of the empty state ("" while a live frame shows).
    qr: HTML of the capture page's QR code ("" for none).
    """

    banner: str
    empty: str
    qr: str


def phone_html(jpeg: bytes | None) -> str:
    """The phone copy of the image as HTML (an inline JPEG) in a box of fixed size (4:3,
    the image fitted inside), so a new frame never changes the sheet's layout."""
    img = "" if jpeg is None else (
        '<img alt="camera" style="width:100%;height:100%;object-fit:contain;display:block" '
        f'src="data:image/jpeg;base64,{base64.b64encode(jpeg).decode("ascii")}">')
    return (f'{_PHONE_STYLE}<div data-testid="hf-phone-camera" style="margin:0 auto 4px;'
            f'max-width:{PHONE_WIDTH_PX}px;aspect-ratio:4/3;background:#202020">{img}</div>')


class CameraView:
    """One viewer's camera view and *Show* switches.

    client: the viewer; show_container: where its *Show* switches go (a server-side
    folder); width_px: the docked panel's width [px];
    on_scene_image: called with the new value when this viewer (in control) switches the
        camera image on W in the 3-D view;
    let: ``let(handle, action)`` of the control gate, or None.
    """

    def __init__(self, client: viser.ClientHandle, show_container, width_px: int,
                 on_scene_image: Callable[[bool], None],
                 let: Callable[[object, str], None] | None = None) -> None:
        gui = client.gui
        self._client = client
        self.panel = gui.add_panel()
        with self.panel.add_tab("Camera", viser.Icon.CAMERA):
            self.banner = gui.add_markdown("")
            self.image = gui.add_image(_BLANK, label="camera", format="jpeg")
            self.empty = gui.add_markdown("", visible=False)
            self.qr = gui.add_html("", visible=False)
        self.panel.dock_left()
        self.panel.set_width(width_px)
        self.phone = gui.add_html(phone_html(None), order=PHONE_ORDER)
        with show_container:
            self.toggles = {key: gui.add_checkbox(label, initial_value=True,
                                                  hint="Only your view changes")
                            for key, label in OVERLAYS}
            self.scene_image = gui.add_checkbox(
                "Camera image on W (3-D)", initial_value=True, disabled=True,
                hint="The camera image warped onto the robot's workspace in the 3-D view "
                     "(everyone sees it: needs control)")
        self.options = OverlayOptions()
        for handle in self.toggles.values():
            handle.on_update(lambda _e: self._options_changed())
            if let is not None:
                let(handle, VIEW)
        self.scene_image.on_update(
            lambda e: on_scene_image(bool(self.scene_image.value))
            if e.client_id is not None else None)
        self._shown: CameraState | None = None
        self._jpeg: bytes | None = None
        self._phone_jpeg: bytes | None = None
        self._docked_at_s = -float("inf")
        self._phone_at_s = -float("inf")
        self.image_period_s = 0.0
        """Least time between two images this page shows [s] (0: every frame); a page on
        the light scene gets fewer (``app.ui.page.scene_quality``)."""
        self.sent_images = {"docked": 0, "phone": 0}
        """Images handed to viser for this viewer, per image (a test counts them)."""

    @property
    def layout(self) -> Layout:
        """What this viewer's page shows now, from the size its browser last reported."""
        camera = self._client.camera
        return layout_of(camera.image_width, camera.image_height)

    def wanted(self, now_s: float) -> tuple[bool, bool]:
        """Whether this frame should send (the docked image, the phone copy) to this
        viewer at monotonic time ``now_s`` [s]: what its page shows every frame, the other
        at most once per ``HIDDEN_IMAGE_PERIOD_S`` (a misjudged page is slow, not blank);
        both every frame until it reports its size or while in doubt; never two within
        ``image_period_s``."""
        layout = self.layout
        docked = now_s - self._docked_at_s >= self.image_period_s
        phone = now_s - self._phone_at_s >= self.image_period_s
        if layout is Layout.DESKTOP:
            return docked, now_s - self._phone_at_s >= HIDDEN_IMAGE_PERIOD_S
        if layout is Layout.PHONE:
            return now_s - self._docked_at_s >= HIDDEN_IMAGE_PERIOD_S, phone
        return docked, phone

    def _options_changed(self) -> None:
        self.options = OverlayOptions(**{k: bool(h.value) for k, h in self.toggles.items()})

    def allow_shared(self, in_control: bool) -> None:
        """The shared switch is usable only while this viewer holds control."""
        if self.scene_image.disabled == in_control:
            self.scene_image.disabled = not in_control

    def show_scene_image(self, visible: bool) -> None:
        """Put the shared switch to the value in force."""
        if self.scene_image.value != visible:
            self.scene_image.value = visible  # type: ignore[misc]  # viser's handle types hide the value setter

    def show(self, state: CameraState, jpeg: bytes | None, phone_jpeg: bytes | None,
             now_s: float) -> None:
        """Show ``state`` and, when given, the image ``jpeg`` (the docked panel) and
        ``phone_jpeg`` (the phone copy) at monotonic time ``now_s`` [s]; sends only what
        changed."""
        old = self._shown
        if old is None or old.banner != state.banner:
            self.banner.content = state.banner
        if old is None or old.empty != state.empty:
            self.empty.content = state.empty
            self.empty.visible = bool(state.empty)
        if old is None or old.qr != state.qr:
            self.qr.content = state.qr
            self.qr.visible = bool(state.qr)
        self._shown = state
        if jpeg is not None and jpeg is not self._jpeg:
            self._jpeg = jpeg
            # pre-encoded, shared by the viewers with the same overlays: set viser's
            # encoded payload directly instead of re-encoding an array per viewer
            self.image._format = "jpeg"
            self.image._data = jpeg
            self._docked_at_s = now_s
            self.sent_images["docked"] += 1
        if phone_jpeg is not None and phone_jpeg is not self._phone_jpeg:
            self._phone_jpeg = phone_jpeg
            self._phone_at_s = now_s
            self.phone.content = phone_html(phone_jpeg)
            self.sent_images["phone"] += 1

