"""H → W: the paper's K_s plus rotation and offset, or an affine map."""

from __future__ import annotations

import numpy as np
import pytest

from app.errors import CalibrationError, InvalidInputError
from app.geometry import WorkspaceMap

PTS = np.array([[0.0, 0.0], [0.45, 0.0], [0.45, 0.7], [0.0, 0.7], [0.2, 0.3]])


def test_similarity_scales_rotates_and_offsets():
    m = WorkspaceMap(scale=2.0, rotation_rad=np.pi / 2, offset_m=(0.1, -0.2))
    np.testing.assert_allclose(m.plane_to_workspace([[1.0, 0.0]]), [[0.1, 1.8]], atol=1e-12)
    np.testing.assert_allclose(m.workspace_to_plane(m.plane_to_workspace(PTS)), PTS, atol=1e-12)


def test_fit_recovers_a_similarity_and_an_affine_map():
    truth = WorkspaceMap(scale=0.6, rotation_rad=0.3, offset_m=(0.05, 0.1))
    fit = WorkspaceMap.fit(PTS, truth.plane_to_workspace(PTS))
    assert fit.scale == pytest.approx(0.6) and fit.rotation_rad == pytest.approx(0.3)
    np.testing.assert_allclose(fit.offset_m, (0.05, 0.1), atol=1e-12)
    A = np.array([[0.8, 0.1, 0.02], [-0.05, 1.3, 0.04]])
    affine = WorkspaceMap.fit(PTS, PTS @ A[:, :2].T + A[:, 2], method="affine")
    np.testing.assert_allclose(affine.affine, A, atol=1e-12)
    np.testing.assert_allclose(affine.matrix[:2], A, atol=1e-12)


def test_bounds_and_replace():
    m = WorkspaceMap(bounds_m=(0.0, 0.0, 0.45, 0.7))
    assert m.contains(np.array([[0.1, 0.1], [0.5, 0.1], [np.nan, 0.2]])).tolist() == [True, False,
                                                                                        False]
    assert m.replace(scale=0.5).scale == 0.5 and m.scale == 1.0


@pytest.mark.parametrize("kwargs, word", [
    ({"scale": 0.0}, "K_s"), ({"scale": float("nan")}, "K_s"), ({"offset_m": (1.0,)}, "offset_m"),
    ({"affine": np.zeros((2, 3))}, "singular"), ({"bounds_m": (1, 0, 0, 1)}, "bounds_m"),
])
def test_invalid_maps_are_refused(kwargs, word):
    with pytest.raises(InvalidInputError, match=word):
        WorkspaceMap(**kwargs)


def test_fit_needs_enough_spread_points():
    with pytest.raises(CalibrationError, match="collinear"):
        WorkspaceMap.fit(PTS[:2].repeat(2, axis=0)[:3], PTS[:3], method="affine")
    with pytest.raises(CalibrationError, match="at least 2"):
        WorkspaceMap.fit(PTS[:1], PTS[:1])
    with pytest.raises(InvalidInputError, match="valid choices"):
        WorkspaceMap.fit(PTS, PTS, method="projective")
