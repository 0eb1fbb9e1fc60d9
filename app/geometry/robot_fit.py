"""W → R: the robot workspace plane placed in the robot's base frame, fitted from point pairs.

W frame: a plane in front of the robot, points (x, y) in [m] on it, z = 0 on the plane.
``T_robot_workspace`` (4, 4) maps W coordinates into the robot base frame R; its top-left
block is ``scale · R`` with R a rotation (scale = 1 unless method="similarity").
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from app.checks import finite_matrix
from app.errors import CalibrationError, InvalidInputError, choices_message
from app.transform import Transform

FIT_METHODS = ("rigid", "similarity", "paper")
"""rigid: 3-D rotation + translation (Kabsch). similarity: plus one scale (Umeyama).
paper: the original eq. 7, a 2-D fit in the robot's x-y plane where cos θ and sin θ are free
unknowns and z is the mean of the robot points; kept for comparison."""

OUTLIER_FACTOR = 3.0
"""A pair is an outlier when its residual exceeds this many times the median residual."""

OUTLIER_FLOOR_M = 1e-4
"""…and exceeds this absolute residual in [m] (so noise-free fits report none)."""


@dataclass(frozen=True)
class RobotFit:
    """A W → R transform and, when fitted, how well it fits its pairs.

    T_robot_workspace: (4, 4) float64, W → R, translation in [m].
    method: one of :data:`FIT_METHODS`, or "given" for a transform set by hand.
    points_w: (N, 3) the pairs' W points in [m] (z = 0 on the plane); (0, 3) when given.
    points_r: (N, 3) the pairs' robot tool positions in R in [m].
    residuals_m: (N,) distance in [m] between each robot point and its mapped W point.
    loo_errors_m: (N,) the same, with the transform refitted without that pair
        (leave-one-out: how well an unseen point is predicted); NaN where the rest is
        degenerate.
    """

    T_robot_workspace: np.ndarray
    method: str = "given"
    points_w: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))
    points_r: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))
    residuals_m: np.ndarray = field(default_factory=lambda: np.zeros(0))
    loo_errors_m: np.ndarray = field(default_factory=lambda: np.zeros(0))

    def __post_init__(self) -> None:
        T = finite_matrix("T_robot_workspace", self.T_robot_workspace, (4, 4))
        if self.method not in FIT_METHODS + ("given",):
            raise InvalidInputError(choices_message("fit method", self.method,
                                                    FIT_METHODS + ("given",)))
        s = np.cbrt(np.linalg.det(T[:3, :3]))
        R = T[:3, :3] / s if s > 0 else T[:3, :3]
        if not (s > 0) or not np.allclose(R @ R.T, np.eye(3), atol=1e-6) \
                or not np.allclose(T[3], [0, 0, 0, 1]):
            raise InvalidInputError("T_robot_workspace must be scale × rotation (det R = +1) "
                                    "plus translation, last row [0, 0, 0, 1]")
        object.__setattr__(self, "T_robot_workspace", T)
        for name in ("points_w", "points_r"):
            arr = np.asarray(getattr(self, name), dtype=np.float64).reshape(-1, 3)
            object.__setattr__(self, name, arr)
        for name in ("residuals_m", "loo_errors_m"):
            object.__setattr__(self, name, np.asarray(getattr(self, name), dtype=np.float64))

    @classmethod
    def from_transform(cls, T_robot_workspace: np.ndarray) -> RobotFit:
        """A transform (4, 4) W → R set by hand (no pairs, no quality figures)."""
        return cls(T_robot_workspace=np.asarray(T_robot_workspace, dtype=np.float64))

    @property
    def scale(self) -> float:
        """Scale of the linear part (1 for rigid fits), dimensionless."""
        return float(np.cbrt(np.linalg.det(self.T_robot_workspace[:3, :3])))

    @property
    def rms_m(self) -> float:
        """RMS of ``residuals_m`` in [m] (NaN without pairs)."""
        if len(self.residuals_m) == 0:
            return float("nan")
        return float(np.sqrt(np.mean(self.residuals_m ** 2)))

    @property
    def outliers(self) -> np.ndarray:
        """(K,) int indices of pairs whose residual is > 3× the median (and > 0.1 mm)."""
        r = self.residuals_m
        if len(r) == 0:
            return np.zeros(0, dtype=int)
        limit = max(OUTLIER_FACTOR * float(np.median(r)), OUTLIER_FLOOR_M)
        return np.flatnonzero(r > limit)

    def workspace_to_robot(self, xy_w: np.ndarray) -> np.ndarray:
        """Points (N, 2) on W, or (N, 3) in W's frame, in [m] → (N, 3) in R [m]."""
        pts = _lift(np.asarray(xy_w, dtype=np.float64), "xy_w")
        return Transform(self.T_robot_workspace).apply(pts)

    def robot_to_workspace(self, p_r: np.ndarray) -> np.ndarray:
        """Points (N, 3) in R [m] → (N, 3) in W's frame [m] (z: distance off the plane)."""
        pts = np.asarray(p_r, dtype=np.float64).reshape(-1, 3)
        return Transform(self.T_robot_workspace).inverse().apply(pts)

    def residual_table(self) -> str:
        """Per-pair W point, robot point, residual and leave-one-out error, in [mm]."""
        lines = [f"W → R fit ({self.method}, scale {self.scale:.5f}), "
                 f"{len(self.residuals_m)} pairs",
                 "  #      W x      W y     R x     R y     R z   resid    LOO  [mm]"]
        flagged = set(self.outliers.tolist())
        for i, (w, r, e, l) in enumerate(zip(self.points_w, self.points_r, self.residuals_m,
                                             self.loo_errors_m)):
            mark = "  outlier" if i in flagged else ""
            lines.append(f"{i:3d} {w[0]*1e3:8.1f} {w[1]*1e3:8.1f} {r[0]*1e3:7.1f} "
                         f"{r[1]*1e3:7.1f} {r[2]*1e3:7.1f} {e*1e3:7.2f} {l*1e3:6.2f}{mark}")
        if len(self.residuals_m):
            lines.append(f"RMS {self.rms_m*1e3:.2f} mm, max {self.residuals_m.max()*1e3:.2f} mm,"
                         f" LOO RMS {np.sqrt(np.nanmean(self.loo_errors_m ** 2))*1e3:.2f} mm")
        return "\n".join(lines)


def fit_robot_workspace(points_w: np.ndarray, points_r: np.ndarray,
                        method: str = "rigid") -> RobotFit:
    """Fit W → R from ≥ 3 non-collinear pairs.

    points_w: (N, 2) points on W in [m] (or (N, 3) with z in W's frame).
    points_r: (N, 3) robot tool positions in R in [m], measured at those points.
    method: one of :data:`FIT_METHODS`.
    Raises :class:`CalibrationError` with fewer than 3 pairs or collinear W points.
    """
    if method not in FIT_METHODS:
        raise InvalidInputError(choices_message("fit method", method, FIT_METHODS))
    w = _lift(np.asarray(points_w, dtype=np.float64), "points_w")
    r = np.asarray(points_r, dtype=np.float64)
    if r.ndim != 2 or r.shape[1] != 3:
        raise InvalidInputError(f"points_r must have shape (N, 3) in [m], got {r.shape}")
    if len(w) != len(r):
        raise InvalidInputError(f"points_w has {len(w)} points but points_r has {len(r)}")
    if not (np.all(np.isfinite(w)) and np.all(np.isfinite(r))):
        raise InvalidInputError("point pairs contain NaN or infinite values")
    _check_spread(w)
    T = _solve(w, r, method)
    residuals = np.linalg.norm(Transform(T).apply(w) - r, axis=1)
    loo = np.full(len(w), np.nan)
    for i in range(len(w)):
        keep = np.arange(len(w)) != i
        try:
            _check_spread(w[keep])
            Ti = _solve(w[keep], r[keep], method)
        except CalibrationError:
            continue
        loo[i] = np.linalg.norm(Transform(Ti).apply(w[i]) - r[i])
    return RobotFit(T_robot_workspace=T, method=method, points_w=w, points_r=r,
                    residuals_m=residuals, loo_errors_m=loo)


def _lift(a: np.ndarray, name: str) -> np.ndarray:
    if a.ndim == 1 and a.shape[0] in (2, 3):
        a = a[None, :]
    if a.ndim != 2 or a.shape[1] not in (2, 3):
        raise InvalidInputError(f"{name} must have shape (N, 2) or (N, 3) in [m], got {a.shape}")
    if a.shape[1] == 2:
        a = np.column_stack([a, np.zeros(len(a))])
    return a


def _check_spread(w: np.ndarray) -> None:
    if len(w) < 3:
        raise CalibrationError(f"the W → R fit needs at least 3 point pairs, got {len(w)}")
    sv = np.linalg.svd(w - w.mean(axis=0), compute_uv=False)
    if sv[0] < 1e-6 or sv[1] < 1e-3 * sv[0]:
        raise CalibrationError("the W points are (nearly) collinear, so the rotation about "
                               "their line is undetermined; add points off that line")


def _solve(w: np.ndarray, r: np.ndarray, method: str) -> np.ndarray:
    T = np.eye(4)
    if method == "paper":
        # Eq. 7: [x_R; y_R] = [[a, b], [-b, a]] [x_W; y_W] + t, a and b unconstrained.
        n = len(w)
        A = np.zeros((2 * n, 4))
        A[0::2] = np.column_stack([w[:, 0], w[:, 1], np.ones(n), np.zeros(n)])
        A[1::2] = np.column_stack([w[:, 1], -w[:, 0], np.zeros(n), np.ones(n)])
        a, b, tx, ty = np.linalg.lstsq(A, r[:, :2].ravel(), rcond=None)[0]
        s = float(np.hypot(a, b))
        T[:3, :3] = np.array([[a, b, 0.0], [-b, a, 0.0], [0.0, 0.0, s]])
        T[:3, 3] = [tx, ty, r[:, 2].mean()]
        return T
    mw, mr = w.mean(axis=0), r.mean(axis=0)
    cw, cr = w - mw, r - mr
    U, D, Vt = np.linalg.svd(cr.T @ cw / len(w))
    S = np.diag([1.0, 1.0, np.sign(np.linalg.det(U) * np.linalg.det(Vt)) or 1.0])
    R = U @ S @ Vt
    scale = 1.0
    if method == "similarity":
        scale = float(np.trace(np.diag(D) @ S) / ((cw ** 2).sum() / len(w)))
    T[:3, :3] = scale * R
    T[:3, 3] = mr - scale * R @ mw
    return T
