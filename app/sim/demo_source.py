"""``demo``: a built-in simulated operator over a synthetic image of the table.

A scripted right hand does the paper's protocol again and again: OPEN at a point, INDEX
held there, INDEX moving to the next point, OPEN again. The image is rendered from the
:class:`~app.sim.demo_rig.DemoRig` camera, so ``calibration/default.yaml`` (the
profile of that rig) maps it into the robot workspace.

The drawn hand is not a photograph, so the neural network would not find it: the frames
are :class:`~app.sources.ScriptedFrame` objects that carry the scripted
:class:`~app.types.Hand` and the pipeline uses those instead of the tracker. Every real
source goes through the HandTracker.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable
from dataclasses import dataclass

import cv2
import numpy as np

from app.config import SourceConfig
from app.sim.demo_hand import hand_skeleton, place_hand
from app.sim.demo_rig import DemoRig
from app.sources import ThreadedSource
from app.transform import Transform
from app.types import HAND_CONNECTIONS, Hand, Roi

Overlay = Callable[[np.ndarray, DemoRig], None]
"""Draws into each frame's table image in place, under the hand (e.g. a calibration board
at a known pose); called once per frame from the capture thread."""

_PX_PER_M = 1500.0
_HAND_HEIGHT_M = 0.03
_SKIN_BGR = (120, 160, 215)
_SHADOW_BGR = (60, 80, 100)


@dataclass(frozen=True)
class DemoPhase:
    """One step of the script: ``pose`` ``open``/``index`` for ``duration_s`` [s], the index
    tip going from ``start_m`` to ``end_m`` (table frame, [m])."""

    pose: str
    duration_s: float
    start_m: tuple[float, float]
    end_m: tuple[float, float]


def default_script(rig: DemoRig) -> tuple[DemoPhase, ...]:
    """OPEN 0.8 s → INDEX held 1.2 s → INDEX moving 1.5 s, around four points of H."""
    w, d = rig.workspace_m
    points = [(0.25 * w, 0.3 * d), (0.75 * w, 0.3 * d), (0.7 * w, 0.75 * d), (0.3 * w, 0.7 * d)]
    phases = []
    for i, p in enumerate(points):
        q = points[(i + 1) % len(points)]
        phases += [DemoPhase("open", 0.8, p, p), DemoPhase("index", 1.2, p, p),
                   DemoPhase("index", 1.5, p, q)]
    return tuple(phases)


class DemoSource(ThreadedSource):
    """The simulated operator at ``config.fps``.

    rig: the simulated camera and table (default: :class:`DemoRig`).
    script: the phases played in a loop (default: :func:`default_script`).
    """

    is_demo = True

    def __init__(self, config: SourceConfig, rig: DemoRig | None = None,
                 script: tuple[DemoPhase, ...] | None = None) -> None:
        super().__init__("demo")
        self.rig = rig or DemoRig(image_size=(config.width, config.height),
                                  K=_scaled_K(config.width, config.height))
        self._script = script or default_script(self.rig)
        self._config = config
        self._overlays: list[Overlay] = []
        self._lock = threading.Lock()
        self._table = self._render_table()
        self._t0 = 0.0
        self._skeletons = {p.pose: hand_skeleton(p.pose) for p in self._script}
        self.show_hand = True
        """False: the operator steps away (no hand drawn or reported), e.g. while the
        calibration wizard is shown a board."""

    def add_overlay(self, overlay: Overlay) -> None:
        """Call ``overlay(image, rig)`` on every frame from now on, before the hand is drawn."""
        self.replace_overlay(None, overlay)

    def remove_overlay(self, overlay: Overlay) -> None:
        """Stop drawing ``overlay``."""
        self.replace_overlay(overlay, None)

    def replace_overlay(self, old: Overlay | None, new: Overlay | None) -> None:
        """Draw ``new`` instead of ``old`` from the next frame on, in one step: no frame
        has neither (None: nothing to stop drawing, or nothing new to draw)."""
        with self._lock:
            if old is not None:
                self._overlays.remove(old)
            if new is not None:
                self._overlays.append(new)

    def start(self) -> None:
        self._t0 = time.monotonic()
        super().start()

    def phase_at(self, t_s: float) -> tuple[str, np.ndarray]:
        """Pose name and index-tip anchor (2,) in [m] at script time ``t_s`` [s]."""
        total = sum(p.duration_s for p in self._script)
        t = t_s % total
        for phase in self._script:
            if t < phase.duration_s:
                a = t / phase.duration_s
                a = a * a * (3.0 - 2.0 * a)
                anchor = (1 - a) * np.asarray(phase.start_m) + a * np.asarray(phase.end_m)
                return phase.pose, anchor
            t -= phase.duration_s
        last = self._script[-1]
        return last.pose, np.asarray(last.end_m, dtype=float)

    def render(self, t_s: float, draw_hand: bool = True) -> tuple[np.ndarray, Hand]:
        """The image (H, W, 3) uint8 and the scripted hand at script time ``t_s`` [s]
        (the hand is drawn into the image only when ``draw_hand``)."""
        pose, anchor = self.phase_at(t_s)
        tremor = 0.0007 * np.array([np.sin(7.1 * t_s), np.cos(5.3 * t_s)])
        yaw = 0.12 * np.sin(0.6 * t_s)
        points_table = place_hand(self._skeletons[pose], anchor + tremor, yaw, _HAND_HEIGHT_M)
        image = self._table.copy()
        with self._lock:
            overlays = tuple(self._overlays)
        for overlay in overlays:
            overlay(image, self.rig)
        hand = self._hand_from_table(points_table)
        if draw_hand:
            self._draw_hand(image, points_table, hand.keypoints_px)
        return image, hand

    def _run(self) -> None:
        period = 1.0 / self._config.fps
        next_t = time.monotonic()
        while not self._stop.is_set():
            now = time.monotonic()
            image, hand = self.render(now - self._t0, draw_hand=self.show_hand)
            hands = (hand,) if self.show_hand else ()
            self._publish(self._make_frame(image, timestamp_s=now, hands=hands))
            next_t += period
            if next_t < time.monotonic():
                next_t = time.monotonic()
            self._stop.wait(max(0.0, next_t - time.monotonic()))

    def _hand_from_table(self, points_table: np.ndarray) -> Hand:
        rig = self.rig
        uv = rig.project(points_table).astype(np.float32)
        depth = rig.depth(points_table)
        z_rel = (rig.K[0, 0] * (depth - depth[0]) / (depth[0] * rig.image_size[0]))
        in_camera = Transform(rig.T_camera_table).apply(points_table)
        world = in_camera - in_camera[[0, 5, 9, 13, 17]].mean(axis=0)
        lo, hi = uv.min(axis=0), uv.max(axis=0)
        side = float(max(hi - lo)) * 1.6
        roi = Roi(center_px=((lo + hi) / 2).astype(np.float32),
                  size_px=np.array([side, side], dtype=np.float32), rotation_rad=0.0)
        return Hand(keypoints_px=uv, keypoints_z=z_rel.astype(np.float32),
                    world_m=world.astype(np.float32), score=1.0, presence=1.0,
                    handedness="Right", roi=roi, handedness_score=1.0, track_id=0)

    def _draw_hand(self, image: np.ndarray, points_table: np.ndarray, uv: np.ndarray) -> None:
        rig = self.rig
        shadow = points_table.copy()
        shadow[:, :2] += np.array([0.012, -0.012])
        shadow[:, 2] = 0.0
        width_px = max(2, int(round(rig.K[0, 0] * 0.017 / rig.camera_height_m)))
        for pts, colour in ((rig.project(shadow), _SHADOW_BGR), (uv, _SKIN_BGR)):
            p = np.round(pts).astype(np.int32)
            cv2.fillConvexPoly(image, cv2.convexHull(p[[0, 1, 2, 5, 9, 13, 17]]), colour,
                               cv2.LINE_AA)
            for a, b in HAND_CONNECTIONS:
                cv2.line(image, tuple(p[a]), tuple(p[b]), colour, width_px, cv2.LINE_AA)
            for q in p[[4, 8, 12, 16, 20]]:
                cv2.circle(image, tuple(q), width_px // 2, colour, -1, cv2.LINE_AA)

    def _render_table(self) -> np.ndarray:
        rig = self.rig
        w, d = rig.workspace_m
        x_min, y_max, margin = rig.texture_origin_m()
        tex_w = int(round((w + 2 * margin) * _PX_PER_M))
        tex_h = int(round((d + 2 * margin) * _PX_PER_M))
        tex = np.empty((tex_h, tex_w, 3), np.uint8)
        tex[:] = (70, 110, 150)
        rows = np.arange(tex_h)[:, None]
        tex[:, :, 0] = np.clip(70 + 12 * np.sin(rows / 9.0), 0, 255).astype(np.uint8)

        def to_tex(x: float, y: float) -> tuple[int, int]:
            return int(round((x - x_min) * _PX_PER_M)), int(round((y_max - y) * _PX_PER_M))

        pad = 0.02
        cv2.rectangle(tex, to_tex(-pad, d + pad), to_tex(w + pad, -pad), (235, 235, 235), -1)
        step = 0.05
        for x in np.arange(0.0, w + 1e-9, step).tolist():
            cv2.line(tex, to_tex(x, 0), to_tex(x, d), (200, 200, 200), 2)
        for y in np.arange(0.0, d + 1e-9, step).tolist():
            cv2.line(tex, to_tex(0, y), to_tex(w, y), (200, 200, 200), 2)
        cv2.rectangle(tex, to_tex(0, d), to_tex(w, 0), (60, 60, 60), 4)
        for x, y in ((0, 0), (w, 0), (w, d), (0, d)):
            cv2.circle(tex, to_tex(x, y), int(0.008 * _PX_PER_M), (30, 30, 30), -1)
        cv2.arrowedLine(tex, to_tex(0, 0), to_tex(0.05, 0), (0, 0, 200), 5, tipLength=0.2)
        cv2.arrowedLine(tex, to_tex(0, 0), to_tex(0, 0.05), (0, 160, 0), 5, tipLength=0.2)
        H = rig.homography_image_table(_PX_PER_M)
        image = cv2.warpPerspective(tex, H, rig.image_size, flags=cv2.INTER_AREA,
                                    borderValue=(70, 110, 150))
        cv2.rectangle(image, (4, 4), (262, 32), (30, 30, 30), -1)
        cv2.putText(image, "DEMO: simulated operator", (10, 24), cv2.FONT_HERSHEY_SIMPLEX,
                    0.6, (255, 255, 255), 1, cv2.LINE_AA)
        return image


def _scaled_K(width: int, height: int) -> np.ndarray:
    """The demo camera matrix for an image of ``width`` x ``height`` [px] (fx = 0.9375 w)."""
    f = 0.9375 * width
    return np.array([[f, 0.0, width / 2.0], [0.0, f, height / 2.0], [0.0, 0.0, 1.0]])
