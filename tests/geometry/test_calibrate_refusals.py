"""``handsfree calibrate`` refuses what the wizard refuses, in the same words: a duplicate
view, a table plane tilted from the profile's; and a new plane is centred on W."""

from __future__ import annotations

import shutil

import cv2
import numpy as np
import pytest

from app.cli import main
from app.geometry import CalibrationProfile, WorkspaceMap, load_camera, save_camera

from .conftest import SIM_K, SIM_SIZE, render_board
from .test_calibration_session import BOARD, FLAT, MOVED, TILTED, _camera

BOARD_SPEC = "chessboard:9x6:25mm"


def _write(path, image):
    assert cv2.imwrite(str(path), image)
    return path


def test_calibrate_camera_refuses_a_duplicate_view_naming_both_files(tmp_path, capsys):
    folder = tmp_path / "views"
    folder.mkdir()
    flat = render_board(BOARD, FLAT)
    _write(folder / "a.png", flat)
    _write(folder / "a_again.png", np.roll(flat, 3, axis=0))  # held still: 3 px lower
    _write(folder / "b.png", render_board(BOARD, MOVED))
    out = tmp_path / "camera.yaml"
    assert main(["calibrate", "camera", "--images", str(folder), "--board", BOARD_SPEC,
                 "--out", str(out)]) == 1
    captured = capsys.readouterr()
    assert "refused a_again.png: this view is almost the same as a.png" in captured.out
    assert "Move or tilt the board between views" in captured.out
    assert "2 views captured, at least 3 are needed" in captured.err
    assert not out.exists(), "a refused calibration writes nothing"


@pytest.mark.slow
def test_calibrate_camera_fits_without_the_duplicate(synthetic_views, tmp_path, capsys):
    folder = tmp_path / "views"
    shutil.copytree(synthetic_views.folder, folder)
    name, image = synthetic_views.images[4]
    again = name.replace(".png", "_again.png")  # sorts after it
    _write(folder / again, np.roll(image, 2, axis=1))
    out = tmp_path / "camera.yaml"
    assert main(["calibrate", "camera", "--images", str(folder), "--board", BOARD_SPEC,
                 "--out", str(out)]) == 0
    assert f"refused {again}: this view is almost the same as {name}" in capsys.readouterr().out
    camera = load_camera(out)
    assert sorted(camera.view_names) == sorted(n for n, _ in synthetic_views.images)
    assert camera.fx == pytest.approx(SIM_K[0, 0], rel=synthetic_views.rel_f)


def _profile_on_the_table(tmp_path):
    """A profile whose table plane is FLAT, W 0.45 × 0.7 m, and the camera file."""
    T_rw = np.eye(4)
    T_rw[:3, 3] = [0.5, 0.0, 0.1]
    path = tmp_path / "mine.yaml"
    CalibrationProfile.synthetic(SIM_K, SIM_SIZE, FLAT, T_rw, name="mine",
                                 workspace=WorkspaceMap(scale=1.5, offset_m=(0.9, -0.4),
                                                        bounds_m=(0.0, 0.0, 0.45, 0.7))
                                 ).save(path)
    cam_file = tmp_path / "camera.yaml"
    save_camera(_camera(), cam_file)
    return path, cam_file


def _plane(cam_file, image, profile, *extra):
    return main(["calibrate", "plane", "--camera", str(cam_file), "--image", str(image),
                 "--board", BOARD_SPEC, "--profile", str(profile), *extra])


def test_calibrate_plane_refuses_a_board_tilted_from_the_profiles_table(tmp_path, capsys):
    profile, cam_file = _profile_on_the_table(tmp_path)
    before = profile.read_bytes()
    tilted = _write(tmp_path / "tilted.png", render_board(BOARD, TILTED))
    assert _plane(cam_file, tilted, profile) == 1
    err = capsys.readouterr().err
    assert "this board is tilted 33° from the table found before (at most 15°)" in err
    assert "pass --camera-moved" in err and "is unchanged" in err
    assert profile.read_bytes() == before

    assert _plane(cam_file, tilted, profile, "--camera-moved") == 0
    saved = CalibrationProfile.load(profile)
    normal = saved.plane.T_camera_plane[:3, 2]
    assert abs(normal @ TILTED[:3, 2]) == pytest.approx(1.0, abs=1e-4)


def test_a_new_plane_from_the_command_line_is_centred_on_w(tmp_path, capsys):
    profile, cam_file = _profile_on_the_table(tmp_path)
    # the board lies on the same table, 0.18 m further: accepted, H's origin moves with it
    moved_on_table = FLAT @ np.array([[1, 0, 0, 0.18], [0, 1, 0, 0.1], [0, 0, 1, 0],
                                      [0, 0, 0, 1.0]])
    image = _write(tmp_path / "table.png", render_board(BOARD, moved_on_table))
    assert _plane(cam_file, image, profile) == 0
    assert "the middle of the image maps to W's centre" in capsys.readouterr().out
    saved = CalibrationProfile.load(profile)
    assert saved.workspace.scale == 1.5 and saved.name == "mine"
    middle_h = saved.plane.pixel_to_plane(np.array([[960.0, 540.0]]))[:, :2]
    np.testing.assert_allclose(saved.workspace.plane_to_workspace(middle_h)[0], [0.225, 0.35],
                               atol=1e-9)

    assert _plane(cam_file, image, profile, "--keep-offset") == 0
    assert "offset kept from the base profile (--keep-offset)" in capsys.readouterr().out
    assert CalibrationProfile.load(profile).workspace.offset_m == saved.workspace.offset_m
