"""The calibrate, board and evaluate commands, run as a user runs them."""

from __future__ import annotations

import re

import numpy as np
import pytest

from app.cli import main
from app.geometry import (
    Board,
    CalibrationProfile,
    CameraCalibration,
    WorkspaceMaster,
    WorkspacePlane,
    load_camera,
    look_at,
    save_camera,
)
from app.geometry.boards import DEFAULT_BOARD, charuco_sheet, master_sheet, rasterize

from .conftest import SIM_K, SIM_SIZE, sim_camera, sim_pose


@pytest.mark.slow
def test_calibrate_camera_prints_figures_and_writes_intrinsics(chessboard_views, tmp_path,
                                                               capsys):
    out = tmp_path / "camera.yaml"
    assert main(["calibrate", "camera", "--images", str(chessboard_views.folder), "--board",
                 "chessboard:9x6:25mm", "--out", str(out)]) == 0
    captured = capsys.readouterr()
    first = chessboard_views.images[0][0]
    assert "RMS" in captured.out and first in captured.out and "coverage" in captured.out
    assert "finding corners" in captured.err  # progress bar
    cam = load_camera(out)
    assert cam.fx == pytest.approx(chessboard_views.K[0, 0], rel=chessboard_views.rel_f)
    assert len(cam.view_names) == 10


def test_bad_board_spec_is_reported_by_argparse(capsys):
    with pytest.raises(SystemExit):
        main(["calibrate", "camera", "--images", ".", "--board", "hexboard:1x1:1mm"])
    assert "valid choices: chessboard, charuco" in capsys.readouterr().err


def _sim_profile(tmp_path, dist=None):
    path = tmp_path / "base.yaml"
    T_rw = np.eye(4)
    T_rw[:3, 3] = [0.5, 0.0, 0.1]
    CalibrationProfile.synthetic(K=sim_camera().K,
                                 dist=sim_camera().dist if dist is None else dist,
                                 image_size=sim_camera().image_size, T_camera_plane=sim_pose(),
                                 T_robot_workspace=T_rw).save(path)
    return path


def test_calibrate_plane_from_points_and_robot_from_pairs(tmp_path, capsys):
    base = _sim_profile(tmp_path)
    cam_file = tmp_path / "camera.yaml"
    save_camera(sim_camera(), cam_file)
    truth = WorkspacePlane.from_pose(sim_camera(), sim_pose())
    xy = np.array([[0, 0], [0.45, 0], [0.45, 0.7], [0, 0.7], [0.2, 0.35]])
    uv = truth.plane_to_pixel(xy)
    points = tmp_path / "markers.csv"
    points.write_text("point,u_px,v_px,x_mm,y_mm\n" + "".join(
        f"P{i},{u:.4f},{v:.4f},{x * 1e3:.1f},{y * 1e3:.1f}\n"
        for i, ((u, v), (x, y)) in enumerate(zip(uv, xy))))
    profile_path = tmp_path / "mine.yaml"
    assert main(["calibrate", "plane", "--camera", str(cam_file), "--points", str(points),
                 "--profile", str(profile_path), "--base", str(base)]) == 0
    out = capsys.readouterr().out
    assert "reprojection RMS" in out and "from the table" in out and "P4" in out
    loaded = CalibrationProfile.load(profile_path)
    np.testing.assert_allclose(loaded.plane.T_camera_plane, truth.T_camera_plane, atol=1e-5)

    pairs = tmp_path / "pairs.csv"
    w = xy
    r = np.column_stack([w[:, 0] + 0.6, w[:, 1] - 0.1, np.full(5, 0.05)])
    r[2, 1] += 0.02  # one bad pair
    pairs.write_text("w_x_mm,w_y_mm,r_x_m,r_y_m,r_z_m\n" + "".join(
        f"{a * 1e3},{b * 1e3},{c},{d},{e}\n" for (a, b), (c, d, e) in zip(w, r)))
    assert main(["calibrate", "robot", "--pairs", str(pairs), "--profile", str(profile_path)]) == 0
    table = capsys.readouterr().out
    assert "outlier" in table and "LOO" in table
    assert CalibrationProfile.load(profile_path).robot.method == "rigid"
    assert (tmp_path / "mine.yaml.bak").exists()


def test_board_command_writes_true_size_pages(tmp_path, capsys):
    out = tmp_path / "boards.pdf"
    assert main(["board", "--out", str(out)]) == 0
    pdf = out.read_bytes()
    assert pdf.startswith(b"%PDF")
    boxes = [tuple(float(v) for v in m.groups()) for m in
             re.finditer(rb"/MediaBox \[ 0 0 ([\d.]+) ([\d.]+) \]", pdf)]
    mm = 72 / 25.4
    assert boxes[0] == pytest.approx((210 * mm, 297 * mm), abs=0.01)   # A4 board page
    assert boxes[1] == pytest.approx((570 * mm, 820 * mm), abs=0.01)   # master, 450 × 700 + margins
    assert b"square 35.0 mm" in pdf and b"450.0 mm" in pdf and b"700.0 mm" in pdf
    assert "wrote" in capsys.readouterr().out


def test_printed_board_is_detected_at_its_true_size():
    board = Board.parse(DEFAULT_BOARD)
    ppmm = 6.0
    image = rasterize(charuco_sheet(board), ppmm)
    found = board.detect(image)
    assert found is not None and len(found.ids) == len(board.object_points())
    # corner pixels are an exact scaled copy of the board's object points: true size
    A = np.column_stack([found.object_m[:, :2] * 1e3 * ppmm, np.ones(len(found.ids))])
    coef, *_ = np.linalg.lstsq(A, found.image_px, rcond=None)
    np.testing.assert_allclose(coef[:2], np.eye(2), atol=2e-3)
    assert np.abs(A @ coef - found.image_px).max() < 0.3


def test_printed_master_gives_the_plane():
    master = WorkspaceMaster.paper()
    sheet = master_sheet(master)
    image = rasterize(sheet, 2.0)
    uv, xy, ids = master.correspondences(image)
    assert sorted(ids.tolist()) == list(range(13))
    # y runs up the sheet from P0, 60 mm above its bottom edge; pixel centres: mm · 2 − 0.5
    page_mm = np.column_stack([xy[:, 0] * 1e3 + 60.0, sheet.height_mm - 60.0 - xy[:, 1] * 1e3])
    np.testing.assert_allclose(uv, page_mm * 2.0 - 0.5, atol=0.35)


def _master_view():
    """The paper master lying at H seen by the simulated camera (pinhole): image, pose."""
    import cv2

    master = WorkspaceMaster.paper()
    sheet = master_sheet(master)
    sheet_px = rasterize(sheet, 2.0)
    # a camera 1 m above the table (H's z is up), the sheet's top towards the image's top
    T = look_at([0.22, 0.36, 1.0], [0.22, 0.33, 0.0], up=(0.0, 1.0, 0.0))
    # sheet pixel → master metres (P0 60 mm from the left and bottom edges) → camera pixel
    top = (sheet.height_mm - 60.0) * 1e-3
    A = np.array([[0.5e-3, 0, 0.25e-3 - 0.06], [0, -0.5e-3, top - 0.25e-3], [0, 0, 1]])
    H = SIM_K @ np.column_stack([T[:3, 0], T[:3, 1], T[:3, 3]]) @ A
    view = cv2.warpPerspective(sheet_px, H, SIM_SIZE, flags=cv2.INTER_LINEAR, borderValue=255)
    return cv2.cvtColor(view, cv2.COLOR_GRAY2BGR), T


def test_paper_master_seen_by_the_camera_gives_the_plane():
    view, T = _master_view()
    cam = CameraCalibration(K=SIM_K, dist=np.zeros(5), image_size=SIM_SIZE)
    plane = WorkspacePlane.from_master(cam, view, WorkspaceMaster.paper())
    truth = WorkspacePlane.from_pose(cam, T)
    probe = np.array([[0.0, 0.0], [0.45, 0.7], [0.2, 0.4]])
    err = np.linalg.norm(plane.pixel_to_plane(truth.plane_to_pixel(probe)) - probe, axis=1)
    assert err.max() < 1e-3


def test_plane_and_table_one_from_a_photo_of_the_master(tmp_path, capsys):
    import cv2

    view, T = _master_view()
    photo = tmp_path / "master.png"
    cv2.imwrite(str(photo), view)
    cam_file = tmp_path / "camera.yaml"
    save_camera(CameraCalibration(K=SIM_K, dist=np.zeros(5), image_size=SIM_SIZE), cam_file)
    base = _sim_profile(tmp_path, dist=np.zeros(5))
    profile = tmp_path / "mine.yaml"
    assert main(["calibrate", "plane", "--camera", str(cam_file), "--master-image", str(photo),
                 "--profile", str(profile), "--base", str(base)]) == 0
    assert "13 of 13 master markers found" in capsys.readouterr().out
    assert main(["evaluate", "--profile", str(profile), "--master-image", str(photo)]) == 0
    out = capsys.readouterr().out
    assert "Table I" in out and "| P12 | 450.00 | 700.00 |" in out
    mean = next(line for line in out.splitlines() if line.startswith("| *mean*"))
    ex, ey = (float(v) for v in mean.strip("| ").split("|")[-2:])
    assert abs(ex) < 0.5 and abs(ey) < 0.5  # mm: a synthetic view, so E_H is small


def test_evaluate_reproduces_the_papers_table_one_summary(tmp_path, capsys):
    """The paper's Table I values (T and A) give its reported mean and std of E_H."""
    T = [(0, 0), (225, 0), (450, 0), (112.5, 175), (337.5, 175), (0, 350), (225, 350),
         (450, 350), (112.5, 525), (337.5, 525), (0, 700), (225, 700), (450, 700)]
    A = [(-0.66, -0.68), (234.17, 0.99), (462.42, 4.52), (118.14, 180.19), (349.22, 180.91),
         (-0.71, 360.32), (234.13, 359.17), (464.28, 357.07), (118.19, 541.19),
         (351.06, 538.16), (-2.64, 725.08), (235.02, 721.12), (469.87, 716.21)]
    path = tmp_path / "table1.csv"
    path.write_text("point,x_mm,y_mm,a_x_mm,a_y_mm\n" + "".join(
        f"P{i},{t[0]},{t[1]},{a[0]},{a[1]}\n" for i, (t, a) in enumerate(zip(T, A))))
    assert main(["evaluate", "--plane-points", str(path)]) == 0
    out = capsys.readouterr().out
    mean = next(line for line in out.splitlines() if line.startswith("| *mean*"))
    std = next(line for line in out.splitlines() if line.startswith("| *std*"))
    ex, ey = (float(v) for v in mean.strip("| ").split("|")[-2:])
    sx, sy = (float(v) for v in std.strip("| ").split("|")[-2:])
    # paper: -8.26 / 6.36 (x), -10.33 / 7.40 (y); its x column has two typos (P5, P8)
    assert ex == pytest.approx(-8.26, abs=0.02) and ey == pytest.approx(-10.33, abs=0.01)
    assert sx == pytest.approx(6.36, abs=0.1) and sy == pytest.approx(7.40, abs=0.01)


def test_evaluate_skeleton_and_robot_tables(tmp_path, capsys):
    base = _sim_profile(tmp_path)
    rng = np.random.default_rng(0)
    sk = tmp_path / "skeleton.csv"
    rows = ["point,frame,t_u_px,t_v_px,a_u_px,a_v_px"]
    for p in range(3):
        for f in range(7):
            t = np.array([300 + 50 * p, 200.0]) + rng.normal(0, 1, 2)
            a = t + [2.0, -3.0] + rng.normal(0, 1, 2)
            rows.append(f"P{p},{f},{t[0]:.3f},{t[1]:.3f},{a[0]:.3f},{a[1]:.3f}")
    sk.write_text("\n".join(rows) + "\n")
    pos = tmp_path / "positions.csv"
    pos.write_text("point,trial,t_x_mm,t_y_mm,a_x_mm,a_y_mm\n"
                   "P3,0,112.5,175,113.0,176.5\nP3,1,112.5,175,113.2,176.4\n"
                   "P4,0,337.5,175,337.0,174.0\n")
    pairs = tmp_path / "pairs.csv"
    pairs.write_text("w_x_m,w_y_m,r_x_m,r_y_m,r_z_m\n0,0,0.501,0,0.1\n0.2,0,0.7,0.002,0.1\n")
    assert main(["evaluate", "--profile", str(base), "--skeleton", str(sk), "--robot-pairs",
                 str(pairs), "--robot-positions", str(pos)]) == 0
    out = capsys.readouterr().out
    assert "Table II" in out and "Table III — E_W^a" in out and "Table III — E_W^b" in out
    sk_mean = [line for line in out.splitlines() if line.startswith("| *mean*")][0]
    ebar_x, ebar_y = (float(v) for v in sk_mean.strip("| ").split("|")[5:7])
    assert ebar_x == pytest.approx(-2.0, abs=0.6) and ebar_y == pytest.approx(3.0, abs=0.6)
    assert "| P0 | 1.00 | 0.00 |" in out and "| P1 | 0.00 | 2.00 |" in out
    assert "| P3 | 0.60 | 1.45 | 0.10 | 0.05 |" in out
