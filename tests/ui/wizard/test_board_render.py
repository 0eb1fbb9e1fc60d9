"""The synthetic board renderer: what it draws is where the known camera says it is."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from app.errors import InvalidInputError
from app.geometry.board import Board
from app.sim.board_poses import calibration_poses, look_at_board, table_pose
from app.sim.board_render import BoardScene, SimCamera, render_board

K = np.array([[610.0, 0.0, 322.0], [0.0, 606.0, 236.0], [0.0, 0.0, 1.0]])
DIST = np.array([-0.11, 0.05, 0.0008, -0.0006, 0.0])
SIZE = (640, 480)


def _projected(board: Board, T: np.ndarray, ids: np.ndarray) -> np.ndarray:
    uv, _ = cv2.projectPoints(board.object_points()[ids], cv2.Rodrigues(T[:3, :3])[0],
                              T[:3, 3], K, DIST)
    return uv.reshape(-1, 2)


@pytest.mark.parametrize("board", [Board.chessboard(9, 6, 0.025),
                                   Board.charuco(7, 5, 0.04, 0.03, "DICT_5X5_100")],
                         ids=["chessboard", "charuco"])
@pytest.mark.slow
def test_detected_corners_sit_where_the_known_camera_projects_them(board):
    poses = calibration_poses(board, K, SIZE, 4, dist=DIST, seed=3) + [table_pose(board, K, SIZE)]
    scene = BoardScene(board, SimCamera(K, DIST, SIZE), poses)
    for i, T in enumerate(poses):
        scene.pose_index = i
        image = scene()
        assert image.shape == (SIZE[1], SIZE[0], 3) and image.dtype == np.uint8
        found = board.detect(image)
        assert found is not None, f"pose {i}: board not detected"
        assert len(found.ids) >= 0.8 * len(board.object_points())
        err = np.linalg.norm(found.image_px - _projected(board, T, found.ids), axis=1)
        assert err.max() < 0.3, f"pose {i}: corner off by {err.max():.3f} px"


@pytest.mark.slow
def test_views_of_the_renderer_calibrate_back_to_the_known_camera():
    board = Board.chessboard(9, 6, 0.025)
    poses = calibration_poses(board, K, SIZE, 10, dist=DIST, seed=1)
    scene = BoardScene(board, SimCamera(K, DIST, SIZE), poses)
    obj, img = [], []
    for i in range(len(poses)):
        scene.pose_index = i
        found = board.detect(scene())
        obj.append(found.object_m.astype(np.float32))
        img.append(found.image_px.astype(np.float32))
    rms, K_fit, dist_fit, _, _ = cv2.calibrateCamera(obj, img, SIZE, None, None)
    assert rms < 0.15
    np.testing.assert_allclose(K_fit[[0, 1, 0, 1], [0, 1, 2, 2]], K[[0, 1, 0, 1], [0, 1, 2, 2]],
                               rtol=0.005)
    assert abs(dist_fit.ravel()[0] - DIST[0]) < 0.02


@pytest.mark.slow
def test_board_behind_the_camera_or_out_of_view_leaves_the_background():
    board = Board.chessboard(9, 6, 0.025)
    T = look_at_board(board, eye_m=(0.1, 0.06, -0.5))
    T_behind = T.copy()
    T_behind[:3, 3] *= -1.0
    empty = render_board(board, K, DIST, SIZE, T_behind)
    assert board.detect(empty) is None
    assert np.all(empty == empty[0, 0]), "a board behind the camera must not be drawn"
    assert board.detect(render_board(board, K, DIST, SIZE, T)) is not None


def test_scene_hides_the_board_and_rejects_bad_input():
    board = Board.chessboard(9, 6, 0.025)
    scene = BoardScene(board, SimCamera(K, DIST, SIZE), [table_pose(board, K, SIZE)])
    scene.visible = False
    assert board.detect(scene()) is None
    with pytest.raises(InvalidInputError, match="pose_index"):
        scene.pose_index = 5
    with pytest.raises(InvalidInputError, match="K must be"):
        render_board(board, np.eye(2), DIST, SIZE, np.eye(4))
