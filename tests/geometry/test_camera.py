"""Camera calibration on chessboard views (synthetic ones that ship, and the original rig's
photos where ``HANDSFREE_RIG_PHOTOS`` names them), and its rejections."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from app.errors import CalibrationError, InvalidInputError
from app.geometry import Board, CameraCalibration, CameraCalibrationConfig, calibrate_camera

BOARD = Board.chessboard(9, 6, 0.025)


@pytest.mark.slow
def test_views_give_the_cameras_intrinsics(chessboard_views, chessboard_calibration):
    views, cam = chessboard_views, chessboard_calibration
    assert cam.image_size == (1920, 1080)
    assert cam.rms <= views.max_rms_px
    assert cam.fx == pytest.approx(views.K[0, 0], rel=views.rel_f)
    assert cam.fy == pytest.approx(views.K[1, 1], rel=views.rel_f)
    # the rig: the original flipped its images vertically; unflipped cy ≈ 538.5, cx ≈ 962.2
    assert cam.cx == pytest.approx(views.K[0, 2], abs=views.abs_c_px)
    assert cam.cy == pytest.approx(views.K[1, 2], abs=views.abs_c_px)
    assert cam.dist.shape == (5,) and cam.K.shape == (3, 3)
    assert len(cam.per_view) == 10 and np.all(cam.per_view < views.max_rms_px)
    assert cam.rejected == ()
    assert 0.3 < cam.coverage.fraction <= 1.0
    assert "fx, fy" in cam.summary() and views.images[0][0] in cam.summary()


@pytest.mark.slow
def test_blurred_and_empty_views_are_rejected_with_reasons(chessboard_views):
    images = chessboard_views.images
    name, image = images[0]
    extra = [("blurred.png", cv2.GaussianBlur(image, (0, 0), 3.0)),
             ("empty.png", np.full_like(image, 90)),
             ("small.png", cv2.resize(image, (960, 540)))]
    cam = calibrate_camera(list(images[:4]) + extra, BOARD)
    reasons = {r.name: r.reason for r in cam.rejected}
    assert "blurry" in reasons["blurred.png"]
    assert "no chessboard" in reasons["empty.png"]
    assert "960×540" in reasons["small.png"]
    assert cam.view_names == tuple(n for n, _ in images[:4])


def test_a_warped_view_is_dropped_alone_and_the_fit_redone(chessboard_views,
                                                           chessboard_calibration):
    """Corners found in a non-perspective (rubber-sheet) warp of a photo fit no camera."""
    images = chessboard_views.images
    name, image = images[3]
    h, w = image.shape[:2]
    yy, xx = np.mgrid[0:h, 0:w].astype(np.float32)
    warped = cv2.remap(image, xx + 4 * np.sin(2 * np.pi * yy / 120),
                       yy + 4 * np.sin(2 * np.pi * xx / 150), cv2.INTER_LINEAR)
    views = list(images[:3]) + list(images[4:7]) + [("warped.png", warped)]
    cam = calibrate_camera(views, BOARD)
    assert [r.name for r in cam.rejected] == ["warped.png"]
    assert "reprojection RMS" in cam.rejected[0].reason
    assert len(cam.view_names) == 6 and cam.rms < chessboard_views.max_rms_px
    assert cam.fx == pytest.approx(chessboard_calibration.fx, rel=0.01)


@pytest.mark.slow
def test_views_above_the_error_threshold_are_dropped_and_the_fit_redone(chessboard_views):
    tight = chessboard_views.tight_rms_px
    cam = calibrate_camera(chessboard_views.images, BOARD,
                           config=CameraCalibrationConfig(max_view_rms_px=tight))
    dropped = [r for r in cam.rejected if "reprojection" in r.reason]
    assert dropped, "a tight threshold must drop the worst views"
    assert len(cam.view_names) + len(dropped) == 10
    assert np.all(cam.per_view <= tight)


def test_too_few_views_is_a_clear_error(chessboard_views):
    with pytest.raises(CalibrationError, match="usable views"):
        calibrate_camera(chessboard_views.images[:2], BOARD)
    with pytest.raises(CalibrationError, match="no images"):
        calibrate_camera([], BOARD)


@pytest.mark.slow
def test_progress_is_reported_per_view(chessboard_views):
    seen = []
    calibrate_camera(chessboard_views.images[:3], BOARD,
                     progress=lambda i, n, what: seen.append((i, n)))
    assert seen == [(1, 3), (2, 3), (3, 3)]


def test_intrinsics_are_validated():
    with pytest.raises(InvalidInputError, match="K"):
        CameraCalibration(K=np.eye(2), dist=np.zeros(5), image_size=(640, 480))
    with pytest.raises(InvalidInputError, match="dist"):
        CameraCalibration(K=np.eye(3), dist=np.zeros(3), image_size=(640, 480))
    with pytest.raises(InvalidInputError, match="image_size"):
        CameraCalibration(K=np.eye(3), dist=np.zeros(5), image_size=(0, 480))


@pytest.mark.slow
def test_charuco_views_from_captured_frames_calibrate_to_the_true_camera():
    from app.geometry import look_at

    from .conftest import SIM_K, render_board

    board = Board.charuco(7, 5, 0.04, 0.03)
    frames = []
    for k, (dx, dy, tilt) in enumerate([(-0.25, -0.1, 0.35), (0.25, -0.1, -0.35), (0.0, 0.2, 0.3),
                                        (-0.2, 0.2, -0.3), (0.2, 0.15, 0.4), (0.0, -0.2, -0.4)]):
        eye = [0.14 + dx, 0.1 + dy, -0.75]
        target = [0.14 + tilt * 0.3, 0.1 - tilt * 0.2, 0.0]
        frames.append(render_board(board, look_at(eye, target, up=(0.1 * k, -1.0, 0.0))))
    cam = calibrate_camera(frames, board)
    assert cam.view_names[0] == "frame 0" and len(cam.view_names) == 6
    assert cam.rms < 0.1
    np.testing.assert_allclose([cam.fx, cam.fy], [SIM_K[0, 0], SIM_K[1, 1]], rtol=5e-3)
    np.testing.assert_allclose([cam.cx, cam.cy], [SIM_K[0, 2], SIM_K[1, 2]], atol=5.0)
