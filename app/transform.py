"""``Transform``: a 3-D point mapping p ↦ s·R·p + t between two named frames.

Named by its frames, target first: ``T_robot_workspace.apply(p_W)`` gives the points in R.
The matrix is (4, 4) with the top-left block ``s · R`` (R a rotation, s > 0; s = 1 for a
rigid transform, the usual case; the W → R fit may add a scale) and last row [0, 0, 0, 1];
translations in [m].
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from app.errors import InvalidInputError


@dataclass(frozen=True, eq=False)
class Transform:
    """(4, 4) homogeneous transform; ``matrix`` is a read-only float64 copy."""

    matrix: np.ndarray

    def __post_init__(self) -> None:
        T = np.array(self.matrix, dtype=np.float64)
        if T.shape != (4, 4) or not np.all(np.isfinite(T)) \
                or not np.allclose(T[3], [0.0, 0.0, 0.0, 1.0]):
            raise InvalidInputError("a transform must be a finite (4, 4) matrix with last row "
                                    f"[0, 0, 0, 1], got shape {T.shape}")
        T.flags.writeable = False
        object.__setattr__(self, "matrix", T)

    @classmethod
    def from_rotation(cls, R: np.ndarray, t_m: np.ndarray) -> Transform:
        """From a (3, 3) rotation (or scale × rotation) and a (3,) translation in [m]."""
        T = np.eye(4)
        T[:3, :3] = R
        T[:3, 3] = t_m
        return cls(T)

    def apply(self, points: np.ndarray) -> np.ndarray:
        """Points (..., 3) in the source frame → (..., 3) float64 in the target frame."""
        p = np.asarray(points, dtype=np.float64)
        if p.shape[-1:] != (3,):
            raise InvalidInputError(f"points must have shape (..., 3), got {p.shape}")
        T = self.matrix
        return p @ T[:3, :3].T + T[:3, 3]

    def inverse(self) -> Transform:
        """The transform from the target frame back to the source frame."""
        return Transform(np.linalg.inv(self.matrix))

    def __matmul__(self, other: Transform) -> Transform:
        """``T_a_b @ T_b_c`` is ``T_a_c``: apply ``other`` first, then this one."""
        if not isinstance(other, Transform):
            return NotImplemented
        return Transform(self.matrix @ other.matrix)
