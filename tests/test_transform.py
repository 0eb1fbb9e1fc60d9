"""app.transform.Transform: frames compose, invert and map points like the matrix does."""

import numpy as np
import pytest

from app.errors import InvalidInputError
from app.transform import Transform


def _rotation_z(angle_rad: float) -> np.ndarray:
    c, s = np.cos(angle_rad), np.sin(angle_rad)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def test_apply_rotates_then_translates_points_of_any_leading_shape():
    T_b_a = Transform.from_rotation(_rotation_z(np.pi / 2), np.array([1.0, 2.0, 3.0]))
    assert np.allclose(T_b_a.apply(np.array([1.0, 0.0, 0.0])), [1.0, 3.0, 3.0])
    grid = np.zeros((4, 5, 3))
    assert T_b_a.apply(grid).shape == (4, 5, 3)
    assert np.allclose(T_b_a.apply(grid), [1.0, 2.0, 3.0])


def test_composition_and_inverse_follow_the_frame_names():
    rng = np.random.default_rng(0)
    T_b_a = Transform.from_rotation(_rotation_z(0.3), rng.normal(size=3))
    T_c_b = Transform.from_rotation(2.0 * _rotation_z(-1.1), rng.normal(size=3))
    p_a = rng.normal(size=(7, 3))
    assert np.allclose((T_c_b @ T_b_a).apply(p_a), T_c_b.apply(T_b_a.apply(p_a)))
    assert np.allclose(T_b_a.inverse().apply(T_b_a.apply(p_a)), p_a)
    assert np.allclose(T_c_b.inverse().apply(T_c_b.apply(p_a)), p_a)


def test_matrix_is_a_read_only_copy():
    M = np.eye(4)
    T = Transform(M)
    M[0, 3] = 5.0
    assert T.matrix[0, 3] == 0.0
    with pytest.raises(ValueError):
        T.matrix[0, 3] = 1.0


@pytest.mark.parametrize("bad", [np.eye(3), np.full((4, 4), np.nan),
                                 np.vstack([np.eye(4)[:3], [1.0, 0.0, 0.0, 1.0]])])
def test_rejects_what_is_not_a_homogeneous_transform(bad):
    with pytest.raises(InvalidInputError, match="last row"):
        Transform(bad)


def test_rejects_points_that_are_not_3d():
    with pytest.raises(InvalidInputError, match=r"\(\.\.\., 3\)"):
        Transform(np.eye(4)).apply(np.zeros((5, 2)))
