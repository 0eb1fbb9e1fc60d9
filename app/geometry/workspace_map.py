"""H → W: how a point on the user's table maps onto the robot's workspace plane.

The paper's eq. 9 is ``P_W = K_s P_H``; we add a rotation and an offset (a similarity),
or allow a general 2-D affine map when the two workspaces differ in aspect.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from app.checks import Bound, check_ranges, finite_matrix
from app.errors import CalibrationError, InvalidInputError, choices_message

MAP_METHODS = ("similarity", "affine")


@dataclass(frozen=True)
class WorkspaceMap:
    """p_W = scale · R(rotation_rad) · p_H + offset_m, or ``affine`` @ [p_H, 1] when set.

    scale: K_s, dimensionless (metres on W per metre on H), > 0.
    rotation_rad: rotation of H's axes into W's, counter-clockwise in [rad].
    offset_m: (2,) where H's origin lands on W, in [m].
    affine: optional (2, 3) affine matrix (linear part dimensionless, last column in [m]);
        when given it replaces the similarity above.
    bounds_m: optional (4,) reachable region of W as (x_min, y_min, x_max, y_max) in [m].
    """

    scale: float = 1.0
    rotation_rad: float = 0.0
    offset_m: tuple[float, float] = (0.0, 0.0)
    affine: np.ndarray | None = None
    bounds_m: tuple[float, float, float, float] | None = None

    def __post_init__(self) -> None:
        check_ranges(self, {"scale": Bound(0.0, low_open=True, finite=True, symbol="K_s"),
                            "rotation_rad": Bound(finite=True)}, InvalidInputError)
        offset = tuple(float(v) for v in np.asarray(self.offset_m, dtype=np.float64).ravel())
        if len(offset) != 2 or not np.all(np.isfinite(offset)):
            raise InvalidInputError(f"offset_m must be 2 finite values in [m], got "
                                    f"{self.offset_m!r}")
        object.__setattr__(self, "scale", float(self.scale))
        object.__setattr__(self, "rotation_rad", float(self.rotation_rad))
        object.__setattr__(self, "offset_m", offset)
        if self.affine is not None:
            A = finite_matrix("affine", self.affine, (2, 3))
            if abs(np.linalg.det(A[:, :2])) < 1e-9:
                raise InvalidInputError("affine map is singular (it squashes W onto a line)")
            object.__setattr__(self, "affine", A)
        if self.bounds_m is not None:
            b = tuple(float(v) for v in np.asarray(self.bounds_m, dtype=np.float64).ravel())
            if len(b) != 4 or not np.all(np.isfinite(b)) or b[0] >= b[2] or b[1] >= b[3]:
                raise InvalidInputError(f"bounds_m must be (x_min, y_min, x_max, y_max) in [m] "
                                        f"with min < max, got {self.bounds_m!r}")
            object.__setattr__(self, "bounds_m", b)

    @property
    def matrix(self) -> np.ndarray:
        """(3, 3) homogeneous 2-D transform H → W (translation in [m])."""
        M = np.eye(3)
        if self.affine is not None:
            M[:2] = self.affine
        else:
            c, s = np.cos(self.rotation_rad), np.sin(self.rotation_rad)
            M[:2, :2] = self.scale * np.array([[c, -s], [s, c]])
            M[:2, 2] = self.offset_m
        return M

    def plane_to_workspace(self, xy_h: np.ndarray) -> np.ndarray:
        """Points (N, 2) on H [m] → (N, 2) on W [m]."""
        xy = np.asarray(xy_h, dtype=np.float64).reshape(-1, 2)
        M = self.matrix
        return xy @ M[:2, :2].T + M[:2, 2]

    def workspace_to_plane(self, xy_w: np.ndarray) -> np.ndarray:
        """Points (N, 2) on W [m] → (N, 2) on H [m]."""
        xy = np.asarray(xy_w, dtype=np.float64).reshape(-1, 2)
        M = np.linalg.inv(self.matrix)
        return xy @ M[:2, :2].T + M[:2, 2]

    def contains(self, xy_w: np.ndarray) -> np.ndarray:
        """(N,) bool: inside ``bounds_m`` (all True when no bounds are set)."""
        xy = np.asarray(xy_w, dtype=np.float64).reshape(-1, 2)
        if self.bounds_m is None:
            return np.asarray(np.isfinite(xy).all(axis=1))
        x0, y0, x1, y1 = self.bounds_m
        return np.asarray((xy[:, 0] >= x0) & (xy[:, 0] <= x1) & (xy[:, 1] >= y0) & (xy[:, 1] <= y1))

    def replace(self, **changes) -> WorkspaceMap:
        """A copy with some fields changed (validated again)."""
        return dataclasses.replace(self, **changes)

    @classmethod
    def fit(cls, xy_h: np.ndarray, xy_w: np.ndarray, method: str = "similarity") -> WorkspaceMap:
        """Least-squares H → W map from ≥ 2 (similarity) or ≥ 3 (affine) point pairs [m]."""
        if method not in MAP_METHODS:
            raise InvalidInputError(choices_message("workspace map method", method, MAP_METHODS))
        a = np.asarray(xy_h, dtype=np.float64).reshape(-1, 2)
        b = np.asarray(xy_w, dtype=np.float64).reshape(-1, 2)
        if len(a) != len(b):
            raise InvalidInputError(f"xy_h has {len(a)} points, xy_w has {len(b)}")
        need = 2 if method == "similarity" else 3
        if len(a) < need:
            raise CalibrationError(f"a {method} map needs at least {need} point pairs, got "
                                   f"{len(a)}")
        if method == "affine":
            X = np.column_stack([a, np.ones(len(a))])
            if np.linalg.matrix_rank(X) < 3:
                raise CalibrationError("the points are collinear; an affine map is undefined")
            A = np.linalg.lstsq(X, b, rcond=None)[0].T
            return cls(affine=A)
        ca, cb = a - a.mean(0), b - b.mean(0)
        var = (ca ** 2).sum()
        if var < 1e-12:
            raise CalibrationError("the points coincide; a similarity map is undefined")
        # Complex-number least squares: b = z a + t with z = s e^{iθ}.
        za, zb = ca[:, 0] + 1j * ca[:, 1], cb[:, 0] + 1j * cb[:, 1]
        z = (np.conj(za) @ zb) / var
        t = b.mean(0) - np.array([[z.real, -z.imag], [z.imag, z.real]]) @ a.mean(0)
        return cls(scale=float(abs(z)), rotation_rad=float(np.angle(z)), offset_m=tuple(t))
