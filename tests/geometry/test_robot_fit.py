"""W → R fits against a known truth: rigid, similarity and the paper's eq. 7."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from app.errors import CalibrationError, InvalidInputError
from app.geometry import RobotFit, fit_robot_workspace

# The paper's master: 13 markers on a 450 × 700 mm grid.
MASTER = np.array([[0, 0], [225, 0], [450, 0], [112.5, 175], [337.5, 175], [0, 350], [225, 350],
                   [450, 350], [112.5, 525], [337.5, 525], [0, 700], [225, 700], [450, 700]]) / 1e3


def _truth(vertical: bool = False) -> np.ndarray:
    """W → R of a workspace in front of the robot: flat on a table, or upright like the
    paper's glass pane."""
    T = np.eye(4)
    if vertical:
        T[:3, :3] = Rotation.from_euler("xz", [90, 10], degrees=True).as_matrix()
    else:
        T[:3, :3] = Rotation.from_euler("zyx", [25, 2, -1], degrees=True).as_matrix()
    T[:3, 3] = [0.45, -0.30, 0.05]
    return T


def _robot_points(T: np.ndarray, noise_m: float, seed: int = 0) -> np.ndarray:
    p = np.column_stack([MASTER, np.zeros(len(MASTER))]) @ T[:3, :3].T + T[:3, 3]
    return p + np.random.default_rng(seed).normal(0, noise_m, p.shape)


def test_rigid_fit_recovers_the_transform_without_noise():
    T = _truth()
    fit = fit_robot_workspace(MASTER, _robot_points(T, 0.0), method="rigid")
    np.testing.assert_allclose(fit.T_robot_workspace, T, atol=1e-12)
    assert fit.rms_m < 1e-12 and fit.residuals_m.shape == (13,) and fit.loo_errors_m.shape == (13,)
    assert len(fit.outliers) == 0 and fit.scale == pytest.approx(1.0)


@pytest.mark.parametrize("method", ["rigid", "similarity"])
def test_noisy_fit_reports_residuals_at_the_noise_level(method):
    T = _truth()
    noise = 0.5e-3
    fit = fit_robot_workspace(MASTER, _robot_points(T, noise, seed=1), method=method)
    assert 0.5 * noise * np.sqrt(3) < fit.rms_m < 1.5 * noise * np.sqrt(3)
    # leave-one-out predicts an unseen point worse than the fitted ones
    assert np.sqrt(np.mean(fit.loo_errors_m ** 2)) > fit.rms_m
    probe = np.array([[0.3, 0.2]])
    err = np.linalg.norm(fit.workspace_to_robot(probe) - _robot_points_at(T, probe))
    assert err < 1e-3


def _robot_points_at(T: np.ndarray, xy: np.ndarray) -> np.ndarray:
    return np.column_stack([xy, np.zeros(len(xy))]) @ T[:3, :3].T + T[:3, 3]


def test_similarity_finds_the_scale():
    T = _truth()
    T_scaled = T.copy()
    T_scaled[:3, :3] *= 1.8
    fit = fit_robot_workspace(MASTER, _robot_points(T_scaled, 0.0), method="similarity")
    assert fit.scale == pytest.approx(1.8)
    assert fit.rms_m < 1e-9
    rigid = fit_robot_workspace(MASTER, _robot_points(T_scaled, 0.0), method="rigid")
    assert rigid.rms_m > 0.05  # a rigid fit cannot explain a scale


def test_paper_method_fails_on_an_upright_workspace_where_rigid_does_not():
    """Eq. 7 fits only the robot's x-y plane; the paper's W was a vertical glass pane."""
    T = _truth(vertical=True)
    pts = _robot_points(T, 0.2e-3, seed=2)
    rigid = fit_robot_workspace(MASTER, pts, method="rigid")
    paper = fit_robot_workspace(MASTER, pts, method="paper")
    assert rigid.rms_m < 1e-3
    assert paper.rms_m > 0.1
    flat = _robot_points(_truth_flat_z(), 0.2e-3, seed=3)
    assert fit_robot_workspace(MASTER, flat, method="paper").rms_m < 1e-3


def _truth_flat_z() -> np.ndarray:
    T = np.eye(4)
    T[:3, :3] = Rotation.from_euler("z", -30, degrees=True).as_matrix()
    T[:3, 3] = [0.6, 0.1, 0.02]
    return T


def test_a_bad_pair_is_flagged_as_outlier():
    pts = _robot_points(_truth(), 0.3e-3, seed=4)
    pts[6] += [0.0, 0.012, 0.0]  # the tool was 12 mm off marker 6
    fit = fit_robot_workspace(MASTER, pts)
    assert fit.outliers.tolist() == [6]
    assert np.argmax(fit.loo_errors_m) == 6
    assert "outlier" in fit.residual_table().splitlines()[2 + 6]


def test_degenerate_pairs_are_clear_errors():
    pts = _robot_points(_truth(), 0.0)
    with pytest.raises(CalibrationError, match="at least 3"):
        fit_robot_workspace(MASTER[:2], pts[:2])
    on_a_line = [0, 1, 2]  # the first row of markers
    with pytest.raises(CalibrationError, match="collinear"):
        fit_robot_workspace(MASTER[on_a_line], pts[on_a_line])
    with pytest.raises(InvalidInputError, match="valid choices"):
        fit_robot_workspace(MASTER, pts, method="kabsch")
    with pytest.raises(InvalidInputError, match=r"\(N, 3\)"):
        fit_robot_workspace(MASTER, pts[:, :2])
    with pytest.raises(InvalidInputError, match="13 points"):
        fit_robot_workspace(MASTER, pts[:5])


def test_three_pairs_are_enough_and_leave_one_out_says_it_cannot_tell():
    pts = _robot_points(_truth(), 0.0)
    fit = fit_robot_workspace(MASTER[[0, 2, 10]], pts[[0, 2, 10]])
    np.testing.assert_allclose(fit.T_robot_workspace, _truth(), atol=1e-9)
    assert np.isnan(fit.loo_errors_m).all()


def test_given_transform_must_be_a_rotation():
    T = np.eye(4)
    T[2, 2] = -1
    with pytest.raises(InvalidInputError, match="det"):
        RobotFit.from_transform(T)
    fit = RobotFit.from_transform(_truth())
    assert np.isnan(fit.rms_m) and fit.method == "given"
    back = fit.robot_to_workspace(fit.workspace_to_robot(MASTER))
    np.testing.assert_allclose(back[:, :2], MASTER, atol=1e-12)
