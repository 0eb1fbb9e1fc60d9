"""Each viewer's camera image: drawn once per overlay set and frame, whatever the number of
viewers, and the sets really differ in pixels (no browser)."""

from __future__ import annotations

import cv2
import numpy as np

from app.config import DEFAULT_PROFILE
from app.geometry import CalibrationProfile
from app.geometry.mapper import HandMapper
from app.seam.snapshot import StateSnapshot
from app.types import Frame
from app.ui.page.camera_overlays import OverlayOptions
from app.ui.page.camera_view import phone_html
from app.ui.page.overlay_frames import OverlayFrames

SIZE_M = (0.45, 0.7)


def _snap(seq: int) -> StateSnapshot:
    profile = CalibrationProfile.load(DEFAULT_PROFILE)
    w, h = profile.camera.image_size
    frame = Frame(image_bgr=np.full((h, w, 3), 120, np.uint8), timestamp_s=seq * 0.03,
                  index=seq, source="demo")
    return StateSnapshot(seq=seq, time_s=seq * 0.03, frame=frame, source="demo")


def _decode(data: bytes) -> np.ndarray:
    return cv2.imdecode(np.frombuffer(data, np.uint8), cv2.IMREAD_COLOR)


def test_viewers_with_one_overlay_set_share_one_drawing_per_frame() -> None:
    frames = OverlayFrames(HandMapper(CalibrationProfile.load(DEFAULT_PROFILE)), SIZE_M)
    everything, bare = OverlayOptions(), OverlayOptions(workspace=False, legend=False)
    snap = _snap(1)
    first = [frames.jpeg(snap, everything, 640) for _ in range(5)]  # five viewers
    assert frames.renders == 1 and all(data is first[0] for data in first)
    plain = frames.jpeg(snap, bare, 640)
    phone = frames.jpeg(snap, bare, 320)
    assert frames.renders == 2, "a second width must not draw again"
    assert _decode(phone).shape[1] == 320 and _decode(plain).shape[1] == 640
    # the two sets differ where a viewer would see it: W's blue outline, the legend box
    a, b = _decode(first[0]).astype(int), _decode(plain).astype(int)
    blue = lambda im: np.mean((im[..., 0] - im[..., 2]) > 60)  # noqa: E731
    assert blue(a) > 0.003 and blue(b) < 0.0005
    h = a.shape[0]
    assert a[int(h * 0.9):, 10:60].mean() < b[int(h * 0.9):, 10:60].mean() - 30
    frames.jpeg(_snap(2), everything, 640)
    assert frames.renders == 3, "a new frame is drawn again"
    assert frames.jpeg(StateSnapshot(seq=3), everything, 640) is None


def test_the_phone_copy_keeps_its_size_with_or_without_an_image() -> None:
    empty, full = phone_html(None), phone_html(b"\xff\xd8jpeg")
    assert "aspect-ratio:4/3" in empty and "aspect-ratio:4/3" in full
    assert "data:image/jpeg;base64," in full and "<img" not in empty


def test_the_empty_states_image_is_encoded_once_per_width_not_per_frame() -> None:
    from app.ui.page.camera_panel import CameraPanel, EmptyState

    panel = CameraPanel(HandMapper(CalibrationProfile.load(DEFAULT_PROFILE)), SIZE_M)
    panel.empty = EmptyState("Waiting for your camera", "")
    docked, phone = panel.placeholder_jpeg(640), panel.placeholder_jpeg(320)
    for _ in range(3):  # every viewer asks for both widths every frame
        assert panel.placeholder_jpeg(640) is docked  # the same bytes: nothing resent
        assert panel.placeholder_jpeg(320) is phone
    assert cv2.imdecode(np.frombuffer(phone, np.uint8), cv2.IMREAD_COLOR).shape[1] == 320
    panel.empty = EmptyState("No frames from camera:0", "")
    assert panel.placeholder_jpeg(640) != docked
