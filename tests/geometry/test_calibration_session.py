"""The calibration rules both the wizard and ``handsfree calibrate`` follow, on rendered
boards seen by a distortion-free camera (real OpenCV detection and fits)."""

from __future__ import annotations

import numpy as np
import pytest

from app.errors import CalibrationError
from app.geometry import Board, CalibrationProfile, CameraCalibration, WorkspaceMap, look_at
from app.geometry.calibration_session import (
    MAX_TILT_DEG,
    CalibrationSession,
    TiltedPlaneError,
    tilt_deg,
)
from app.geometry.plane import WorkspacePlane

from .conftest import SIM_K, SIM_SIZE, render_board

BOARD = Board.chessboard(9, 6, 0.025)
FLAT = look_at([0.12, 0.05, -0.9], [0.1, 0.07, 0.0], up=(0.08, -1.0, 0.0))
"""The board lying on the table, seen from 0.9 m."""
TILTED = look_at([0.62, 0.05, -0.75], [0.1, 0.07, 0.0], up=(0.08, -1.0, 0.0))
"""The same board seen from 0.5 m to the side: 33.5° from FLAT's normal."""
MOVED = look_at([0.3, 0.15, -0.9], [0.28, 0.17, 0.0], up=(0.08, -1.0, 0.0))
"""FLAT with the board 0.18 m to the left and 0.1 m up in the image."""


def _camera() -> CameraCalibration:
    return CameraCalibration(K=SIM_K, dist=np.zeros(5), image_size=SIM_SIZE)


@pytest.fixture(scope="module")
def views():
    return {"flat": render_board(BOARD, FLAT), "tilted": render_board(BOARD, TILTED),
            "moved": render_board(BOARD, MOVED)}


def test_a_view_almost_the_same_as_an_earlier_one_is_refused_by_name(views):
    session = CalibrationSession(board=BOARD)
    session.add_view("a.png", views["flat"])
    nudged = np.roll(views["flat"], 3, axis=1)  # 3 px to the right: the same view
    with pytest.raises(CalibrationError, match=r"this view is almost the same as a\.png"):
        session.add_view("b.png", nudged)
    assert session.add_view("c.png", views["moved"]).name == "c.png"
    assert [v.name for v in session.views] == ["a.png", "c.png"]
    assert session.coverage((8, 6)).fraction > 0


def test_views_of_another_size_or_without_the_board_are_refused(views):
    session = CalibrationSession(board=BOARD)
    session.add_view("view 1", views["flat"])
    with pytest.raises(CalibrationError, match="960×540 px but the views so far are 1920×1080"):
        session.add_view("view 2", views["tilted"][::2, ::2].copy())
    with pytest.raises(CalibrationError, match="no chessboard:9x6:25mm board found in this frame"):
        session.add_view("view 2", np.full_like(views["flat"], 128))
    with pytest.raises(CalibrationError, match="there is no view 7; captured views: view 1"):
        session.drop_view("view 7")
    with pytest.raises(CalibrationError, match="1 views captured, at least 3 are needed"):
        session.calibrate()
    assert session.camera is None


def test_a_plane_tilted_from_the_last_one_is_refused_unless_the_camera_moved(views):
    camera = _camera()
    flat = WorkspacePlane.from_board(camera, views["flat"], BOARD, z_up=True)
    tilted = WorkspacePlane.from_board(camera, views["tilted"], BOARD, z_up=True)
    truth = np.degrees(np.arccos(abs(FLAT[:3, 2] @ TILTED[:3, 2])))
    assert truth > MAX_TILT_DEG
    assert tilt_deg(tilted, flat) == pytest.approx(truth, abs=0.5)
    session = CalibrationSession(camera=camera)
    assert session.accept_plane(flat, reference=None) is flat
    with pytest.raises(TiltedPlaneError, match=f"tilted {truth:.0f}° from the table") as err:
        session.accept_plane(tilted, reference=session.plane)
    assert err.value.tilt_deg == pytest.approx(truth, abs=0.5)
    assert session.plane is flat, "a refused plane changes nothing"
    session.accept_plane(tilted, reference=flat, camera_moved=True)
    assert session.plane is tilted


def test_the_profile_is_assembled_from_the_session_then_the_active_profile(views, tmp_path):
    camera = _camera()
    T_rw = np.eye(4)
    T_rw[:3, 3] = [0.5, 0.0, 0.1]
    active = CalibrationProfile.synthetic(SIM_K, SIM_SIZE, FLAT, T_rw, name="active",
                                          workspace=WorkspaceMap(scale=2.0,
                                                                 offset_m=(0.3, -0.2)))
    session = CalibrationSession(board=BOARD, camera=camera)
    with pytest.raises(CalibrationError, match="there is no table plane"):
        session.assemble(None, "mine")
    session.accept_plane(WorkspacePlane.from_board(camera, views["flat"], BOARD, z_up=True),
                         reference=active.plane)
    centre_w = np.array([0.225, 0.35])
    offset = session.centre(active, centre_w)
    profile = session.save(tmp_path / "mine.yaml", active, "mine")
    loaded = CalibrationProfile.load(tmp_path / "mine.yaml")
    assert loaded.name == "mine" and loaded.workspace.scale == 2.0
    assert loaded.workspace.offset_m == pytest.approx(offset)
    middle_h = profile.plane.pixel_to_plane(np.array([[960.0, 540.0]]))[:, :2]
    np.testing.assert_allclose(loaded.workspace.plane_to_workspace(middle_h)[0], centre_w,
                               atol=1e-9)
    np.testing.assert_allclose(loaded.robot.T_robot_workspace, T_rw)

    other = CameraCalibration(K=SIM_K * [[1.01], [1.01], [1.0]], dist=np.zeros(5),
                              image_size=SIM_SIZE)
    session.camera = other  # recalibrated after the plane was found
    with pytest.raises(CalibrationError, match=r"do step 2 \(Plane H\) again"):
        session.assemble(active, "mine")
