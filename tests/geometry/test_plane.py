"""The table plane H: exact pixel ↔ plane mapping and honest error predictions."""

from __future__ import annotations

import numpy as np
import pytest

from app.errors import CalibrationError, InvalidInputError
from app.geometry import Board, CameraCalibration, WorkspacePlane, look_at

from .conftest import SIM_K, SIM_SIZE, render_board, sim_camera, sim_pose

TABLE = np.array([[0.0, 0.0], [0.45, 0.0], [0.45, 0.70], [0.0, 0.70]])


def _grid(n: int = 15) -> np.ndarray:
    g = np.linspace(0, 1, n)
    u, v = np.meshgrid(g * 0.45, g * 0.70)
    return np.column_stack([u.ravel(), v.ravel()])


def test_round_trip_is_exact_with_distortion():
    plane = WorkspacePlane.from_pose(sim_camera(), sim_pose())
    xy = _grid()
    uv = plane.plane_to_pixel(xy)
    assert np.all((uv > 0) & (uv < SIM_SIZE)), "the table must be inside the image"
    err = np.linalg.norm(plane.pixel_to_plane(uv) - xy, axis=1)
    assert err.max() < 1e-5  # 0.01 mm


def test_pixel_to_plane_agrees_with_projection_of_rays():
    """Independent check: the 3-D point found must project back onto the same pixel."""
    cam = sim_camera()
    plane = WorkspacePlane.from_pose(cam, sim_pose())
    uv = np.array([[100.0, 80.0], [1800.0, 1000.0], [960.0, 540.0]])
    xy = plane.pixel_to_plane(uv)
    p_c = np.column_stack([xy, np.zeros(3)]) @ plane.T_camera_plane[:3, :3].T \
        + plane.T_camera_plane[:3, 3]
    np.testing.assert_allclose(cam.project(p_c), uv, atol=1e-6)


def test_rays_that_miss_the_table_give_nan():
    cam = CameraCalibration(K=SIM_K, dist=np.zeros(5), image_size=SIM_SIZE)
    # camera tilted towards the horizon: the top rows of the image look above it
    T = look_at([0.0, -1.0, -0.3], [0.0, 2.0, 0.0], up=(0.0, 0.0, -1.0))
    plane = WorkspacePlane.from_pose(cam, T)
    xy = plane.pixel_to_plane(np.array([[960.0, 0.0], [960.0, 1079.0]]))
    assert np.isnan(xy[0]).all() and np.isfinite(xy[1]).all()


def test_from_points_recovers_the_pose():
    cam = sim_camera()
    truth = WorkspacePlane.from_pose(cam, sim_pose())
    xy = _grid(5)
    plane = WorkspacePlane.from_points(cam, truth.plane_to_pixel(xy), xy)
    np.testing.assert_allclose(plane.T_camera_plane, truth.T_camera_plane, atol=1e-7)
    assert plane.rms_px < 1e-6 and plane.num_points == 25


@pytest.mark.parametrize("board", [Board.chessboard(9, 6, 0.025), Board.charuco(7, 5, 0.04, 0.03)],
                         ids=["chessboard", "charuco"])
def test_from_board_finds_the_board_pose(board):
    cam = CameraCalibration(K=SIM_K, dist=np.zeros(5), image_size=SIM_SIZE)
    T = look_at([0.12, 0.05, -0.9], [0.1, 0.07, 0.0], up=(0.08, -1.0, 0.0))
    plane = WorkspacePlane.from_board(cam, render_board(board, T), board)
    assert plane.rms_px < 0.15
    xy = np.array([[0.0, 0.0], [0.1, 0.1], [0.2, 0.12]])
    truth = WorkspacePlane.from_pose(cam, T)
    err = np.linalg.norm(plane.pixel_to_plane(truth.plane_to_pixel(xy)) - xy, axis=1)
    assert err.max() < 5e-4  # 0.5 mm from a single rendered view


@pytest.mark.slow
def test_predicted_error_matches_monte_carlo_with_half_pixel_noise():
    """0.5 px noise on the 6 marker pixels the plane is fitted to (pose error), and on the
    query pixel too (total error): both predictions agree with 400 simulated fits."""
    cam = sim_camera()
    truth = WorkspacePlane.from_pose(cam, sim_pose())
    markers = np.array([[0.0, 0.0], [0.45, 0.0], [0.45, 0.70], [0.0, 0.70], [0.225, 0.35],
                        [0.225, 0.0]])
    queries = np.array([[0.1, 0.1], [0.4, 0.65], [0.225, 0.35]])
    uv_markers, uv_queries = truth.plane_to_pixel(markers), truth.plane_to_pixel(queries)
    sigma = 0.5
    rng = np.random.default_rng(7)
    pose_only, total = [], []
    for _ in range(400):
        noisy = uv_markers + rng.normal(0, sigma, uv_markers.shape)
        plane = WorkspacePlane.from_points(cam, noisy, markers, pixel_sigma_px=sigma)
        pose_only.append(plane.pixel_to_plane(uv_queries) - queries)
        total.append(plane.pixel_to_plane(uv_queries + rng.normal(0, sigma, uv_queries.shape))
                     - queries)
    fit = WorkspacePlane.from_points(cam, uv_markers, markers, pixel_sigma_px=sigma)
    for errors, query_sigma in ((pose_only, 0.0), (total, sigma)):
        mc_rms = np.sqrt((np.asarray(errors) ** 2).sum(axis=2).mean(axis=0))
        cov = fit.point_covariance(uv_queries, query_sigma)
        ratio = np.sqrt(np.trace(cov, axis1=1, axis2=2)) / mc_rms
        assert np.all((ratio > 0.5) & (ratio < 2.0)), f"predicted/MC = {ratio}"
        assert np.all(mc_rms > 1e-4)  # 0.5 px of noise is visible: > 0.1 mm


def test_degenerate_points_are_refused():
    cam = sim_camera()
    truth = WorkspacePlane.from_pose(cam, sim_pose())
    line = np.column_stack([np.linspace(0, 0.4, 5), np.linspace(0, 0.4, 5)])
    with pytest.raises(CalibrationError, match="collinear"):
        WorkspacePlane.from_points(cam, truth.plane_to_pixel(line), line)
    with pytest.raises(CalibrationError, match="at least 4"):
        WorkspacePlane.from_points(cam, truth.plane_to_pixel(TABLE[:3]), TABLE[:3])
    with pytest.raises(InvalidInputError, match="shape"):
        WorkspacePlane.from_points(cam, np.zeros((4, 3)), TABLE)


def test_board_missing_or_wrong_size_image_is_an_error():
    cam = sim_camera()
    with pytest.raises(CalibrationError, match="no chessboard"):
        WorkspacePlane.from_board(cam, np.full((1080, 1920, 3), 128, np.uint8),
                                  Board.chessboard(9, 6, 0.025))
    with pytest.raises(InvalidInputError, match="calibrated at 1920×1080"):
        WorkspacePlane.from_board(cam, np.zeros((480, 640, 3), np.uint8),
                                  Board.chessboard(9, 6, 0.025))


def test_non_rigid_pose_is_refused():
    T = np.eye(4)
    T[0, 0] = -1.0
    T[2, 3] = 1.0
    with pytest.raises(InvalidInputError, match="det"):
        WorkspacePlane.from_pose(sim_camera(), T)


def test_from_board_z_up_reverses_y_and_keeps_the_origin():
    board = Board.charuco(7, 5, 0.04, 0.03)
    cam = CameraCalibration(K=SIM_K, dist=np.zeros(5), image_size=SIM_SIZE)
    image = render_board(board, look_at([0.12, 0.05, -0.9], [0.1, 0.07, 0.0], up=(0.0, -1.0, 0.0)))
    board_frame = WorkspacePlane.from_board(cam, image, board)
    z_up = WorkspacePlane.from_board(cam, image, board, z_up=True)
    assert board_frame.camera_center_h[2] < 0 < z_up.camera_center_h[2]
    uv = board_frame.plane_to_pixel(np.array([[0.0, 0.0], [0.08, 0.12]]))
    np.testing.assert_allclose(z_up.pixel_to_plane(uv), [[0.0, 0.0], [0.08, -0.12]], atol=2e-4)
