"""The camera panel (live image with the skeleton drawn on it) and the HUD."""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np
import viser
from viser._gui_handles import GuiProgressBarHandle  # viser does not export it

from app.perception import draw_hands
from app.sources import ScriptedFrame
from app.teleop.snapshot import STAGES, StateSnapshot

_STAGE_LABELS = {"ik": "IK"}
"""HUD names of the stages in ``STAGES`` that are not shown under their own name."""


@dataclass
class CameraPanelHandles:
    """GUI handles of the camera panel."""

    banner: viser.GuiMarkdownHandle
    image: viser.GuiImageHandle
    progress: GuiProgressBarHandle
    hud: viser.GuiMarkdownHandle
    errors: viser.GuiMarkdownHandle


def hud_markdown(snap: StateSnapshot) -> str:
    """The HUD as Markdown: gesture, mode, progress k/N, gesture state, robot state, IK
    error [mm], fps, source and its dropped frames, per-stage latency [ms]."""
    g = snap.gesture
    k, n = g.progress
    robot = snap.robot
    state = ("E-STOP latched" if robot.estop else
             "disabled (deadman off)" if not robot.enabled else
             f"holding: {robot.reason}" if robot.holding else "moving")
    labels = dict(_STAGE_LABELS)
    if isinstance(snap.frame, ScriptedFrame):
        labels["perception"] = "perception (scripted hand, no tracker)"
    lat = " · ".join(f"{labels.get(s, s)} {snap.latencies_ms[s]:.1f}"
                     for s in STAGES if s in snap.latencies_ms)
    stats = snap.source_stats
    ik = snap.ik
    ik_text = "—" if ik is None or not np.isfinite(ik.error_m) else (
        f"{ik.error_m * 1e3:.1f} mm from target" + (", clipped to W" if ik.clipped else "")
        + ("" if ik.reachable else ", unreachable: nearest pose"))
    return "\n".join([
        f"**Gesture** {g.gesture.value.upper()} · **mode** {g.mode} · **pick** {k}/{n}",
        f"**State** {g.status} · **robot** {state} · **IK** {ik_text}",
        f"**FPS** {snap.fps:.1f} · **source** {snap.source} ({stats.status}, "
        f"{stats.dropped} dropped)",
        f"**Latency [ms]** {lat or '—'}",
    ])


def camera_image(snap: StateSnapshot, width: int) -> np.ndarray | None:
    """The frame with the skeletons and the driving fingertip drawn: (h, ``width``, 3) uint8
    RGB, scaled to ``width`` [px]; None before the first frame."""
    if snap.frame is None:
        return None
    image = draw_hands(snap.frame.image_bgr, list(snap.hands)) if snap.hands else \
        snap.frame.image_bgr.copy()
    if snap.fingertip_px is not None and np.all(np.isfinite(snap.fingertip_px)):
        u, v = (int(round(c)) for c in snap.fingertip_px)
        cv2.circle(image, (u, v), 9, (0, 0, 255), 2, cv2.LINE_AA)
    h, w = image.shape[:2]
    if w != width:
        image = cv2.resize(image, (width, int(round(h * width / w))), interpolation=cv2.INTER_AREA)
    return image[:, :, ::-1]


class CameraPanel:
    """Builds the panel in the current GUI container and refreshes it."""

    def __init__(self, server: viser.ViserServer, width_px: int = 480) -> None:
        self._width = width_px
        blank = np.zeros((int(width_px * 0.75), width_px, 3), np.uint8)
        gui = server.gui
        self.handles = CameraPanelHandles(
            banner=gui.add_markdown(""),
            image=gui.add_image(blank, label="camera", format="jpeg", jpeg_quality=75),
            progress=gui.add_progress_bar(0.0, animated=False),
            hud=gui.add_markdown("waiting for the first frame…"),
            errors=gui.add_markdown(""),
        )

    def update(self, snap: StateSnapshot) -> None:
        """Show ``snap``: image, HUD, demo banner, errors."""
        h = self.handles
        banner = ("**DEMO**: a simulated operator drives the robot; choose a camera or the "
                  "browser as the source to use your own hand." if snap.is_demo else "")
        if h.banner.content != banner:
            h.banner.content = banner
        image = camera_image(snap, self._width)
        if image is not None:
            h.image.image = image
        k, n = snap.gesture.progress
        fraction = 100.0 * k / max(n, 1)
        if h.progress.value != fraction:
            h.progress.value = fraction  # type: ignore[misc]  # viser's handle types hide the value setter
        h.hud.content = hud_markdown(snap)
        errors = "\n".join(f"⚠ **{e}**" for e in snap.errors)
        if snap.worker_restarts:
            errors += f"\n\nworker restarts: {snap.worker_restarts}"
        if h.errors.content != errors:
            h.errors.content = errors
