"""The whole chain pixel → H → W → R of one profile, as one object the pipeline calls.

The H → W map can be changed while the app runs (the scale K_s, rotation, offset); callers
register ``on_update`` callbacks. Each call reads one consistent snapshot, so another thread
may swap the map or the profile at any time.
"""

from __future__ import annotations

import threading
from collections.abc import Callable
from typing import TYPE_CHECKING

import numpy as np

from app.geometry.workspace_map import WorkspaceMap

if TYPE_CHECKING:
    from app.geometry.profile import CalibrationProfile


class HandMapper:
    """Maps fingertip pixels to robot positions with a :class:`CalibrationProfile`.

    Every method takes and returns (N, ·) float64 arrays; a pixel whose ray misses the table
    gives NaN rows, which callers must treat as "no target" (hold the robot still).
    """

    def __init__(self, profile: CalibrationProfile) -> None:
        self._profile = profile
        self._lock = threading.Lock()
        self._callbacks: list[Callable[[HandMapper], None]] = []

    @property
    def profile(self) -> CalibrationProfile:
        """The profile in use (its ``workspace`` is the current H → W map)."""
        return self._profile

    @profile.setter
    def profile(self, profile: CalibrationProfile) -> None:
        with self._lock:
            self._profile = profile
        self._notify()

    @property
    def workspace_map(self) -> WorkspaceMap:
        """The current H → W map; assigning a new one takes effect on the next call."""
        return self._profile.workspace

    @workspace_map.setter
    def workspace_map(self, value: WorkspaceMap) -> None:
        with self._lock:
            self._profile = self._profile.replace(workspace=value)
        self._notify()

    def update_workspace_map(self, **changes) -> WorkspaceMap:
        """Change some H → W fields (scale, rotation_rad, offset_m, affine, bounds_m)."""
        with self._lock:
            new = self._profile.workspace.replace(**changes)
            self._profile = self._profile.replace(workspace=new)
        self._notify()
        return new

    def on_update(self, callback: Callable[[HandMapper], None]) -> Callable[[HandMapper], None]:
        """Call ``callback(mapper)`` after every change of the map or profile."""
        self._callbacks.append(callback)
        return callback

    def snapshot(self) -> HandMapper:
        """A mapper fixed to the profile in use now: every call on it uses that one profile,
        whatever is swapped here meanwhile (one frame is mapped through one chain)."""
        return HandMapper(self._profile)

    def _notify(self) -> None:
        for callback in list(self._callbacks):
            callback(self)

    # --- the chain -----------------------------------------------------------------------

    def pixel_to_plane(self, uv_px: np.ndarray) -> np.ndarray:
        """Pixels (N, 2) [px] → table points (N, 2) in H [m]."""
        return self._profile.plane.pixel_to_plane(uv_px)

    def plane_to_workspace(self, xy_h: np.ndarray) -> np.ndarray:
        """Table points (N, 2) in H [m] → (N, 2) on W [m]."""
        return self._profile.workspace.plane_to_workspace(xy_h)

    def pixel_to_workspace(self, uv_px: np.ndarray) -> np.ndarray:
        """Pixels (N, 2) [px] → (N, 2) on W [m]."""
        profile = self._profile
        return profile.workspace.plane_to_workspace(profile.plane.pixel_to_plane(uv_px))

    def workspace_to_robot(self, xy_w: np.ndarray) -> np.ndarray:
        """Points (N, 2) on W [m] (or (N, 3) in W's frame) → (N, 3) in R [m]."""
        return self._profile.robot.workspace_to_robot(xy_w)

    def pixel_to_robot(self, uv_px: np.ndarray) -> np.ndarray:
        """Pixels (N, 2) [px] → robot positions (N, 3) in R [m]."""
        profile = self._profile
        xy_w = profile.workspace.plane_to_workspace(profile.plane.pixel_to_plane(uv_px))
        return profile.robot.workspace_to_robot(xy_w)

    def robot_to_workspace(self, p_r: np.ndarray) -> np.ndarray:
        """Robot positions (N, 3) in R [m] → (N, 2) on W [m] (dropping the height)."""
        return self._profile.robot.robot_to_workspace(p_r)[:, :2]

    def workspace_to_pixel(self, xy_w: np.ndarray) -> np.ndarray:
        """Points (N, 2) on W [m] → pixels (N, 2) [px] (where they lie on the table)."""
        profile = self._profile
        return profile.plane.plane_to_pixel(profile.workspace.workspace_to_plane(xy_w))

    def workspace_std_m(self, uv_px: np.ndarray, pixel_sigma_px: float = 0.0) -> np.ndarray:
        """(N,) predicted 1-sigma position error in [m] on W for these pixels.

        Combines the plane pose's uncertainty with ``pixel_sigma_px`` [px] of noise on the
        fingertip pixel, scaled through the H → W map.
        """
        profile = self._profile
        cov = profile.plane.point_covariance(uv_px, pixel_sigma_px)
        A = profile.workspace.matrix[:2, :2]
        cov_w = A @ cov @ A.T
        return np.sqrt(np.trace(cov_w, axis1=1, axis2=2))
