"""The live camera image in the 3-D scene, laid onto the robot's workspace W.

Each texel of a texture over W (x_W to the right, y_W up, rows from the top) is a point on
W; the calibrated chain maps it back to the camera pixel that sees it (W → H → pixel,
lens distortion included). Those pixel coordinates are computed once per profile, so a
new frame costs one ``cv2.remap`` at the texture's modest size. The result is the
operator's table, warped into W next to the robot: their hand appears in the robot's
workspace. Done by the UI thread only when a new frame arrives, never by the pipeline.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np
import viser

from app.geometry.mapper import HandMapper

TEXTURE_WIDTH_PX = 192
"""Texture width [px] across W (its height follows W's aspect)."""


@dataclass(frozen=True)
class WorkspaceTexture:
    """Where each texel of W's texture looks in the camera image.

    size_m: W's width and height [m]; map_u, map_v: (rows, cols) float32 pixel
    coordinates for ``cv2.remap``; centre_R: (3,) W's centre in R [m]; wxyz_R: W's
    orientation in R (x_W, y_W, normal), as a quaternion (w, x, y, z).
    """

    size_m: tuple[float, float]
    map_u: np.ndarray
    map_v: np.ndarray
    centre_R: np.ndarray
    wxyz_R: np.ndarray

    @classmethod
    def build(cls, mapper: HandMapper, size_m: tuple[float, float],
              width_px: int = TEXTURE_WIDTH_PX) -> WorkspaceTexture:
        """The texture's pixel maps and pose through ``mapper``'s current profile."""
        w, h = (float(s) for s in size_m)
        cols = int(width_px)
        rows = max(int(round(cols * h / w)), 2)
        x = (np.arange(cols) + 0.5) * w / cols
        y = h - (np.arange(rows) + 0.5) * h / rows  # row 0 is W's top edge
        xx, yy = np.meshgrid(x, y)
        uv = np.asarray(mapper.workspace_to_pixel(np.stack([xx.ravel(), yy.ravel()], 1)), float)
        uv = np.where(np.isfinite(uv), uv, -1.0).astype(np.float32)
        corners = mapper.workspace_to_robot(np.array([[0, 0], [1, 0], [0, 1], [w / 2, h / 2]],
                                                     float))
        ex, ey = corners[1] - corners[0], corners[2] - corners[0]
        ex /= np.linalg.norm(ex)
        ey -= ex * (ex @ ey)
        ey /= np.linalg.norm(ey)
        R = np.stack([ex, ey, np.cross(ex, ey)], axis=1)
        return cls((w, h), uv[:, 0].reshape(rows, cols), uv[:, 1].reshape(rows, cols),
                   np.asarray(corners[3], float), np.asarray(viser.transforms.SO3.from_matrix(R).wxyz))

    def warp(self, image_bgr: np.ndarray) -> np.ndarray:
        """The camera image on W: (rows, cols, 3) uint8 RGB; texels outside the image are
        dark grey."""
        out = cv2.remap(image_bgr, self.map_u, self.map_v, cv2.INTER_LINEAR,
                        borderMode=cv2.BORDER_CONSTANT, borderValue=(40, 40, 40))
        return out[:, :, ::-1]


class WorkspaceImage:
    """The scene node showing the warped camera image on W, and the frustum's image.

    server: the viser server.
    """

    _NODE = "/workspace/camera_image"
    _LIFT_M = 0.003
    """The image floats this far in front of W (toward the robot) so it does not flicker
    against the translucent pane."""

    def __init__(self, server: viser.ViserServer) -> None:
        self._server = server
        self._texture: WorkspaceTexture | None = None
        self.handle: viser.ImageHandle | None = None
        self.visible = True
        self.frames_shown = 0

    def set_geometry(self, mapper: HandMapper, size_m: tuple[float, float]) -> None:
        """Recompute the texture maps and the node's pose (a new profile or K_s)."""
        tex = WorkspaceTexture.build(mapper, size_m)
        self._texture = tex
        blank = np.full(tex.map_u.shape + (3,), 40, np.uint8)
        R = viser.transforms.SO3(tex.wxyz_R).as_matrix()
        self.handle = self._server.scene.add_image(
            self._NODE, blank, render_width=tex.size_m[0], render_height=tex.size_m[1],
            format="jpeg", jpeg_quality=80, cast_shadow=False, receive_shadow=False,
            wxyz=tex.wxyz_R, position=tex.centre_R + self._LIFT_M * R[:, 2],
            visible=self.visible)

    def show(self, image_bgr: np.ndarray) -> np.ndarray | None:
        """Lay a new frame onto W; returns the texture sent (RGB), or None when hidden."""
        if self._texture is None or self.handle is None or not self.visible:
            return None
        texture = self._texture.warp(image_bgr)
        self.handle.image = texture
        self.frames_shown += 1
        return texture

    @staticmethod
    def show_in_frustum(frustum: viser.CameraFrustumHandle | None, image_bgr: np.ndarray,
                        width_px: int = 160) -> None:
        """The raw frame, small, inside the camera frustum."""
        if frustum is None:
            return
        h, w = image_bgr.shape[:2]
        small = cv2.resize(image_bgr, (width_px, max(int(round(h * width_px / w)), 1)),
                           interpolation=cv2.INTER_AREA)
        frustum.image = small[:, :, ::-1]

    def set_visible(self, visible: bool) -> None:
        """Show or hide the image on W."""
        self.visible = visible
        if self.handle is not None:
            self.handle.visible = visible
