"""The demo's simulated set-up: a pinhole camera looking down at a table.

This is the ground truth the demo image is rendered from; ``calibration/default.yaml`` is
the calibration profile of exactly this rig, so the demo runs through the same
pixel → H → W → R chain as a real camera.

Table frame H: origin at the near-left corner of the user workspace, x to the right,
y away from the operator, z up, in [m].
"""

from __future__ import annotations

from dataclasses import dataclass, field

import cv2
import numpy as np

from app.transform import Transform


def _default_K() -> np.ndarray:
    return np.array([[600.0, 0.0, 320.0], [0.0, 600.0, 240.0], [0.0, 0.0, 1.0]])


@dataclass(frozen=True)
class DemoRig:
    """The simulated camera and table.

    image_size: (width, height) in [px].
    K: (3, 3) camera matrix in [px]; no lens distortion.
    camera_height_m: height of the camera centre above the table in [m].
    workspace_m: (width, depth) of the user workspace H on the table in [m].
    """

    image_size: tuple[int, int] = (640, 480)
    K: np.ndarray = field(default_factory=_default_K)
    camera_height_m: float = 0.70
    workspace_m: tuple[float, float] = (0.225, 0.35)

    @property
    def T_camera_table(self) -> np.ndarray:
        """(4, 4) maps table (H) coordinates in [m] into the camera frame C.

        The camera sits above the workspace centre looking straight down; image u grows
        with table x, image v grows toward the operator (table -y).
        """
        R_table_camera = np.array([[1.0, 0.0, 0.0], [0.0, -1.0, 0.0], [0.0, 0.0, -1.0]])
        c = np.array([self.workspace_m[0] / 2, self.workspace_m[1] / 2, self.camera_height_m])
        T = np.eye(4)
        T[:3, :3] = R_table_camera.T
        T[:3, 3] = -R_table_camera.T @ c
        return T

    def project(self, points_table_m: np.ndarray) -> np.ndarray:
        """Pixels of table-frame points.

        points_table_m: (N, 3) in [m] in H (z up from the table).
        Returns (N, 2) float (u, v) in [px].
        """
        pts = np.asarray(points_table_m, dtype=np.float64).reshape(-1, 3)
        T = self.T_camera_table
        rvec, _ = cv2.Rodrigues(T[:3, :3])
        uv, _ = cv2.projectPoints(pts, rvec, T[:3, 3], self.K, np.zeros(5))
        return uv.reshape(-1, 2)

    def depth(self, points_table_m: np.ndarray) -> np.ndarray:
        """(N,) distance in [m] along the optical axis of table-frame points (N, 3)."""
        pts = np.asarray(points_table_m, dtype=np.float64).reshape(-1, 3)
        return Transform(self.T_camera_table).apply(pts)[:, 2]

    def homography_image_table(self, px_per_m: float) -> np.ndarray:
        """(3, 3) maps a top-view texture of the table (``px_per_m`` [px/m], origin at H's
        origin, rows growing with -y from the far edge) into the camera image."""
        w, d = self.workspace_m
        margin = 0.5
        corners_tex = np.array([[0, 0], [1, 0], [1, 1], [0, 1]], dtype=np.float64)
        size = np.array([(w + 2 * margin) * px_per_m, (d + 2 * margin) * px_per_m])
        tex_px = corners_tex * size
        table = np.column_stack([
            -margin + corners_tex[:, 0] * (w + 2 * margin),
            d + margin - corners_tex[:, 1] * (d + 2 * margin),
            np.zeros(4),
        ])
        img_px = self.project(table)
        return cv2.getPerspectiveTransform(tex_px.astype(np.float32), img_px.astype(np.float32))

    def texture_origin_m(self) -> tuple[float, float, float]:
        """(x_min, y_max, margin) in [m] of the texture used by :meth:`homography_image_table`."""
        return (-0.5, self.workspace_m[1] + 0.5, 0.5)
