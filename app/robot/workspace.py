"""The robot workspace W: a bounded rectangle on a plane, placed in the robot frame R."""

from __future__ import annotations

import numpy as np

from app.errors import InvalidInputError
from app.robot.config import WorkspaceConfig
from app.transform import Transform

CLIPPED_BEYOND_M = 1e-3
"""A target is reported clipped only when clipping moved it further than this [m]: a W
calibrated by the wizard lies within a fraction of a millimetre of the robot's configured
one, so a target on the calibrated pane may sit microns below this one's floor (z_W = 0).
It is still moved into the box; only the report ignores such a move."""


class Workspace:
    """W's frame, bounds and the conversions between W and R.

    W: origin at a corner of the rectangle, x_W / y_W along its edges, z_W = x_W × y_W
    the plane's normal. Targets are allowed in the box
    ``[-margin, w + margin] × [-margin, h + margin] × [normal_min, normal_max]`` (W, [m]).
    """

    def __init__(self, config: WorkspaceConfig) -> None:
        self.config = config
        self.T_robot_workspace = np.array(config.T_robot_workspace, dtype=np.float64)
        """(4, 4): maps W coordinates into R."""
        R = self.T_robot_workspace[:3, :3]
        if not np.allclose(R.T @ R, np.eye(3), atol=1e-6) or np.linalg.det(R) < 0:
            raise InvalidInputError("T_robot_workspace must hold a proper rotation")
        self.T_workspace_robot = np.linalg.inv(self.T_robot_workspace)
        w, h = config.size_m
        m = config.margin_m
        self.lower_W = np.array([-m, -m, config.normal_range_m[0]])
        """(3,): lower corner of the allowed box in W, [m]."""
        self.upper_W = np.array([w + m, h + m, config.normal_range_m[1]])
        """(3,): upper corner of the allowed box in W, [m]."""

    @property
    def size_m(self) -> tuple[float, float]:
        """(width along x_W, height along y_W) in [m]."""
        return self.config.size_m

    @property
    def normal_R(self) -> np.ndarray:
        """(3,): z_W, the plane's unit normal, in R."""
        return self.T_robot_workspace[:3, 2].copy()

    @property
    def center_R(self) -> np.ndarray:
        """(3,): centre of the rectangle in R, [m]."""
        w, h = self.config.size_m
        return self.to_robot(np.array([w / 2, h / 2, 0.0]))

    @property
    def corners_R(self) -> np.ndarray:
        """(4, 3): the rectangle's corners in R, [m], in order (0,0), (w,0), (w,h), (0,h)."""
        w, h = self.config.size_m
        return self.to_robot(np.array([[0, 0, 0], [w, 0, 0], [w, h, 0], [0, h, 0]], float))

    def to_robot(self, p_W: np.ndarray) -> np.ndarray:
        """Map points from W into R.

        p_W: (..., 3) in [m], or (..., 2) for points on the pane (z_W = 0).
        Returns (..., 3) in [m].
        """
        p = np.asarray(p_W, dtype=np.float64)
        if p.shape[-1] == 2:
            p = np.concatenate([p, np.zeros(p.shape[:-1] + (1,))], axis=-1)
        if p.shape[-1] != 3:
            raise InvalidInputError(f"p_W must have shape (..., 2) or (..., 3), got {p.shape}")
        return Transform(self.T_robot_workspace).apply(p)

    def to_workspace(self, p_R: np.ndarray) -> np.ndarray:
        """Map points from R into W. p_R: (..., 3) in [m]. Returns (..., 3) in [m]."""
        p = np.asarray(p_R, dtype=np.float64)
        if p.shape[-1] != 3:
            raise InvalidInputError(f"p_R must have shape (..., 3), got {p.shape}")
        return Transform(self.T_workspace_robot).apply(p)

    def contains(self, p_R: np.ndarray) -> bool:
        """Whether a point of R (3,) in [m] lies in the allowed box."""
        p = self.to_workspace(p_R)
        return bool(np.all(p >= self.lower_W - 1e-12) and np.all(p <= self.upper_W + 1e-12))

    def clip(self, p_R: np.ndarray) -> tuple[np.ndarray, bool]:
        """Clip a point of R (3,) in [m] into the allowed box; returns (point (3,), clipped):
        the point always lies in the box, ``clipped`` says it was moved more than
        :data:`CLIPPED_BEYOND_M`."""
        p = self.to_workspace(p_R)
        q = np.clip(p, self.lower_W, self.upper_W)
        moved = float(np.max(np.abs(q - p)))
        inside = self.to_robot(q) if moved > 1e-12 else np.asarray(p_R, dtype=np.float64).copy()
        return inside, moved > CLIPPED_BEYOND_M
