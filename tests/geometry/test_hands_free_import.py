"""Import of the original Hands-Free files, written here as small synthetic examples."""

from __future__ import annotations

import re

import cv2
import numpy as np
import pytest
import yaml

from app.cli import main
from app.errors import ProfileError
from app.geometry import PAPER_POINTS_M, look_at
from app.geometry.hands_free_import import import_hands_free
from app.geometry.mapper import HandMapper

SQUARE_M = 0.025
HEIGHT = 1080
K_FLIPPED = np.array([[1063.14, 0.0, 962.16], [0.0, 1064.50, 540.46], [0.0, 0.0, 1.0]])
D_FLIPPED = np.array([0.05, -0.07, 0.0012, -0.0009, 0.0])


def _original_pose() -> np.ndarray:
    """T_camera_plane of the original: pose of the board (in squares) in flipped images."""
    return look_at(np.array([8.0, 12.0, -40.0]), np.array([9.0, 14.0, 0.0]), up=(0.0, -1.0, 0.0))


def _truth_robot() -> np.ndarray:
    T = np.eye(4)
    T[:3, :3] = cv2.Rodrigues(np.array([1.5, 0.05, 0.1]))[0]  # W upright, like the glass pane
    T[:3, 3] = [0.55, -0.25, 0.15]
    return T


def _write_original(folder, noise_m=0.3e-3):
    """Both files of the original system, in the shapes its code writes."""
    T = _original_pose()
    entries = [{"K": K_FLIPPED.tolist()}, {"D": [D_FLIPPED.tolist()]},
               {"R": T[:3, :3].tolist()}, {"t": [[v] for v in T[:3, 3].tolist()]},
               {"Rd": cv2.Rodrigues(T[:3, :3])[0].ravel().tolist()}, {"td": T[:3, 3].tolist()}]
    (folder / "camera_calibration.yaml").write_text(yaml.safe_dump(entries))
    T_rw = _truth_robot()
    w = np.column_stack([PAPER_POINTS_M, np.zeros(13)])
    robot = w @ T_rw[:3, :3].T + T_rw[:3, 3]
    robot += np.random.default_rng(5).normal(0, noise_m, robot.shape)
    M = np.array([[0.98, 0.17, 0.55], [-0.17, 0.98, -0.25], [0.0, 0.0, 1.0]])
    # exactly as the original writes it: yaml.dump of a list of one-key maps, Master in cm
    (folder / "robot_workspace_calibration.yaml").write_text(yaml.dump([
        {"Master": (PAPER_POINTS_M * 100).tolist()}, {"Robot": robot.tolist()},
        {"Calibration": M.tolist()}]))
    return robot


def _original_pixel(xy_squares: np.ndarray) -> np.ndarray:
    """Where the original system saw a table point: its flipped image, its units."""
    T = _original_pose()
    pts = np.column_stack([xy_squares, np.zeros(len(xy_squares))])
    uv, _ = cv2.projectPoints(pts, cv2.Rodrigues(T[:3, :3])[0], T[:3, 3], K_FLIPPED, D_FLIPPED)
    return uv.reshape(-1, 2)


def test_import_unflips_and_keeps_every_table_point_where_the_original_put_it(tmp_path):
    _write_original(tmp_path)
    result = import_hands_free(tmp_path, square_m=SQUARE_M)
    profile = result.profile
    assert profile.camera.cy == pytest.approx(1079 - 540.46)
    assert profile.camera.cx == pytest.approx(962.16)
    xy_squares = np.array([[0.0, 0.0], [8.0, 5.0], [17.0, 27.0]])
    uv_flipped = _original_pixel(xy_squares)
    uv = np.column_stack([uv_flipped[:, 0], (HEIGHT - 1) - uv_flipped[:, 1]])
    # the original: P_W = K_s · P_H with K_s = 1, P_H in squares → metres
    np.testing.assert_allclose(HandMapper(profile).pixel_to_workspace(uv), xy_squares * SQUARE_M,
                               atol=1e-7)
    assert result.second_pose is not None and set(result.second_pose) == {"Rd", "td"}


def test_import_refits_w_to_r_and_reports_residuals(tmp_path):
    robot = _write_original(tmp_path)
    result = import_hands_free(tmp_path)
    fit = result.profile.robot
    assert fit.method == "rigid" and 0.2e-3 < fit.rms_m < 0.8e-3
    np.testing.assert_allclose(fit.workspace_to_robot(PAPER_POINTS_M), robot, atol=2e-3)
    assert result.fits["paper"].rms_m > 10 * fit.rms_m  # eq. 7 cannot fit an upright W
    report = result.report()
    assert "rigid" in report and "similarity" in report and "paper" in report
    assert "original" in report and len(report.splitlines()) >= 13 + 4


def test_cli_import_prints_the_table_and_writes_a_profile(tmp_path, capsys):
    _write_original(tmp_path)
    out = tmp_path / "imported.yaml"
    assert main(["calibrate", "import-hands-free", str(tmp_path), "--out", str(out)]) == 0
    text = capsys.readouterr().out
    assert "W → R residuals" in text and "cy 538.54" in text and "RMS" in text
    rows = [line.split() for line in text.splitlines() if re.match(r"\s*\d+\s+-?\d", line)]
    assert len(rows) == 13  # one residual row per marker, the refit's residual in [mm]
    rigid = [float(r[3]) for r in rows]
    assert 0.0 < max(rigid) < 2.0
    assert out.exists()
    assert main(["calibrate", "show", str(out)]) == 0
    assert "affine" in capsys.readouterr().out  # the reflection that undoes the flip


def test_missing_or_malformed_files_name_the_problem(tmp_path, capsys):
    with pytest.raises(ProfileError, match="camera_calibration.yaml not found"):
        import_hands_free(tmp_path)
    _write_original(tmp_path)
    (tmp_path / "camera_calibration.yaml").write_text(yaml.safe_dump([{"K": [[1, 0], [0, 1]]}]))
    with pytest.raises(ProfileError, match="'K' must have shape"):
        import_hands_free(tmp_path)
    assert main(["calibrate", "import-hands-free", str(tmp_path)]) == 1
    assert "'K' must have shape" in capsys.readouterr().err


def test_the_originals_list_shape_and_a_plain_mapping_give_the_same_profile(tmp_path):
    robot = _write_original(tmp_path)
    text = (tmp_path / "robot_workspace_calibration.yaml").read_text()
    assert text.startswith("- Master:\n")  # the original's own shape, not a guess
    listed = import_hands_free(tmp_path)
    entries = yaml.safe_load(text)
    (tmp_path / "robot_workspace_calibration.yaml").write_text(
        yaml.safe_dump({k: v for e in entries for k, v in e.items()}))
    mapped = import_hands_free(tmp_path)
    np.testing.assert_allclose(listed.profile.robot.points_w[:, :2], PAPER_POINTS_M, atol=1e-12)
    np.testing.assert_allclose(mapped.profile.robot.workspace_to_robot(PAPER_POINTS_M),
                               listed.profile.robot.workspace_to_robot(PAPER_POINTS_M),
                               atol=1e-12)
    np.testing.assert_allclose(listed.profile.robot.workspace_to_robot(PAPER_POINTS_M), robot,
                               atol=2e-3)


def test_a_robot_file_of_another_shape_or_a_repeated_key_is_refused(tmp_path):
    _write_original(tmp_path)
    path = tmp_path / "robot_workspace_calibration.yaml"
    entries = yaml.safe_load(path.read_text())
    path.write_text(yaml.dump(entries + [{"Master": [[0.0, 0.0]]}]))
    with pytest.raises(ProfileError, match="'Master' appears twice"):
        import_hands_free(tmp_path)
    path.write_text(yaml.dump([entries[0], {"Robot": 1, "extra": 2}]))
    with pytest.raises(ProfileError, match="list of one-key maps .Master, Robot, Calibration"):
        import_hands_free(tmp_path)
    path.write_text(yaml.dump(entries[1:]))
    with pytest.raises(ProfileError, match="'Master' is missing"):
        import_hands_free(tmp_path)
