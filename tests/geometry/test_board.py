"""Boards: parsing what users type, their geometry, and finding them in images."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from app.errors import ConfigError
from app.geometry import Board, look_at, parse_length_m

from .conftest import render_board


def test_parse_reads_the_cli_forms_with_units():
    board = Board.parse("chessboard:9x6:25mm")
    assert (board.kind, board.cols, board.rows) == ("chessboard", 9, 6)
    assert board.square_m == pytest.approx(0.025)
    charuco = Board.parse("charuco:7x5:4cm:30mm:DICT_4X4_50")
    assert charuco.marker_m == pytest.approx(0.03) and charuco.dictionary == "DICT_4X4_50"
    assert Board.parse(charuco.spec) == charuco
    assert parse_length_m("0.5m") == 0.5


@pytest.mark.parametrize("spec, words", [
    ("square:9x6:25mm", ["chessboard", "charuco"]),
    ("chessboard:9by6:25mm", ["9x6"]),
    ("chessboard:9x6:25", ["unit", "mm"]),
    ("chessboard:9x6", ["fields"]),
    ("charuco:7x5:40mm:30mm:DICT_NOPE", ["DICT_5X5_100"]),
    ("charuco:7x5:40mm:50mm", ["marker"]),
])
def test_bad_board_specs_say_what_is_valid(spec, words):
    with pytest.raises(ConfigError) as err:
        Board.parse(spec)
    for word in words:
        assert word in str(err.value)


def test_object_points_are_a_metric_grid_from_the_first_corner():
    pts = Board.chessboard(9, 6, 0.025).object_points()
    assert pts.shape == (54, 3)
    np.testing.assert_allclose(pts[0], [0, 0, 0])
    np.testing.assert_allclose(pts[1], [0.025, 0, 0])
    np.testing.assert_allclose(pts[9], [0, 0.025, 0])
    np.testing.assert_allclose(pts[-1], [0.2, 0.125, 0])


def test_charuco_geometry_matches_opencv_board():
    board = Board.charuco(7, 5, 0.04, 0.03)
    cv_board = board.cv_charuco_board()
    corners = np.asarray(cv_board.getChessboardCorners())
    np.testing.assert_allclose(board.object_points(), corners - corners[0], atol=1e-6)
    assert len(board.marker_ids()) == 17
    markers = board.marker_object_points()
    assert markers.shape == (17, 4, 3)
    # every marker is a 30 mm square
    sides = np.linalg.norm(markers[:, 1] - markers[:, 0], axis=1)
    np.testing.assert_allclose(sides, 0.03, atol=1e-6)


@pytest.mark.parametrize("board", [Board.chessboard(9, 6, 0.025), Board.charuco(7, 5, 0.04, 0.03)],
                         ids=["chessboard", "charuco"])
def test_detect_finds_sub_pixel_corners_where_the_camera_projects_them(board):
    T = look_at([0.1, 0.05, -0.8], [0.1, 0.07, 0.0], up=(0.1, -1.0, 0.0))
    image = render_board(board, T)
    found = board.detect(image)
    assert found is not None and len(found.ids) == len(board.object_points())
    from .conftest import SIM_K
    uv, _ = cv2.projectPoints(found.object_m, cv2.Rodrigues(T[:3, :3])[0], T[:3, 3], SIM_K,
                              np.zeros(5))
    err = np.linalg.norm(found.image_px - uv.reshape(-1, 2), axis=1)
    assert err.max() < 0.15
    assert found.sharpness_px < 2.6


@pytest.mark.slow
def test_blur_widens_the_measured_edges():
    board = Board.chessboard(9, 6, 0.025)
    image = render_board(board, look_at([0.1, 0.06, -0.7], [0.1, 0.06, 0.0], up=(0, -1, 0)))
    sharp = board.detect(image).sharpness_px
    blurred = board.detect(cv2.GaussianBlur(image, (0, 0), 2.0)).sharpness_px
    assert blurred > sharp + 2.0


def test_no_board_gives_none():
    blank = np.full((480, 640, 3), 200, np.uint8)
    assert Board.chessboard(9, 6, 0.025).detect(blank) is None
    assert Board.charuco(7, 5, 0.04, 0.03).detect(blank) is None
