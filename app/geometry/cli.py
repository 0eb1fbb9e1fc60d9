"""``handsfree calibrate camera|plane|robot|import-hands-free|show``.

Each step prints its quality figures. The camera step writes an intrinsics file; the plane
step writes (or updates) a profile; the robot step refits W → R inside a profile. The
camera and plane steps go through a :class:`CalibrationSession`, so they refuse what the
wizard refuses (duplicate views, a table plane tilted from the profile's) in its words.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

from app.errors import CalibrationError, ConfigError
from app.geometry.board import parse_length_m
from app.geometry.boards import board_argument
from app.geometry.calibration_session import CalibrationSession, TiltedPlaneError
from app.geometry.camera import CameraCalibrationConfig, load_images, read_image
from app.geometry.hands_free_import import import_hands_free
from app.geometry.master import WorkspaceMaster
from app.geometry.plane import WorkspacePlane
from app.geometry.profile import CalibrationProfile, load_camera, save_camera
from app.geometry.records import Records
from app.geometry.robot_fit import FIT_METHODS, fit_robot_workspace

DEFAULT_BASE = Path(__file__).resolve().parents[2] / "calibration" / "default.yaml"
"""The demo profile shipped with the project (written by the app; see its README)."""


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="handsfree calibrate",
                                description="Calibrate the camera, the table plane H and the "
                                            "W → R transform; each step prints its errors.")
    sub = p.add_subparsers(dest="step", required=True)

    cam = sub.add_parser("camera", help="intrinsics from board photos")
    cam.add_argument("--images", required=True, type=Path, help="folder of board images")
    cam.add_argument("--board", required=True, type=board_argument,
                     help="chessboard:COLSxROWS:SQUARE (inner corners) or "
                          "charuco:SQXxSQY:SQUARE:MARKER[:DICT], e.g. chessboard:9x6:25mm")
    cam.add_argument("--out", type=Path, help="write the intrinsics to this YAML file")
    cam.add_argument("--max-view-rms", type=float, default=1.0,
                     help="drop views above this reprojection RMS [px] (default 1.0)")
    cam.add_argument("--max-edge-width", type=float, default=4.0,
                     help="reject views whose edges are wider [px] (blur; default 4.0)")

    plane = sub.add_parser("plane", help="the table plane H from a board image or marker points")
    plane.add_argument("--camera", type=Path, required=True,
                       help="intrinsics file (from 'calibrate camera') or a profile")
    src = plane.add_mutually_exclusive_group(required=True)
    src.add_argument("--image", type=Path, help="image of a board lying at H's origin")
    src.add_argument("--master-image", type=Path,
                     help="image of the printed workspace master (handsfree board) at H")
    src.add_argument("--points", type=Path,
                     help="CSV with columns u_px, v_px, x_m|x_mm, y_m|y_mm (≥ 4 markers)")
    plane.add_argument("--board", type=board_argument, help="board in --image (as for camera)")
    plane.add_argument("--board-frame", action="store_true",
                       help="with --image: H is the board's own frame (z into the table) "
                            "instead of x along its columns, y against its rows, z up")
    plane.add_argument("--master-marker", default="40mm",
                       help="marker side of the master in --master-image (default 40mm)")
    plane.add_argument("--profile", type=Path, required=True,
                       help="profile to write; created from --base when it does not exist")
    plane.add_argument("--base", type=Path, default=DEFAULT_BASE,
                       help="profile whose H → W map and W → R fit a new profile starts from "
                            f"(default {DEFAULT_BASE})")
    plane.add_argument("--camera-moved", action="store_true",
                       help="the camera moved since --profile's plane: accept a new plane at "
                            "any angle to it (else one tilted over 15° is refused)")
    plane.add_argument("--keep-offset", action="store_true",
                       help="keep the H → W offset (else it is set so the middle of the image "
                            "maps to the centre of W's bounds)")

    robot = sub.add_parser("robot", help="refit W → R from point pairs")
    robot.add_argument("--pairs", type=Path, required=True,
                       help="CSV with columns w_x, w_y, r_x, r_y, r_z, each _m, _cm or _mm")
    robot.add_argument("--profile", type=Path, required=True, help="profile to update")
    robot.add_argument("--method", choices=FIT_METHODS, default="rigid")
    robot.add_argument("--dry-run", action="store_true", help="print the fit, save nothing")

    imp = sub.add_parser("import-hands-free", help="profile from the original system's files")
    imp.add_argument("folder", type=Path,
                     help="folder with camera_calibration.yaml and "
                          "robot_workspace_calibration.yaml")
    imp.add_argument("--out", type=Path, help="write the new profile here")
    imp.add_argument("--square", default="25mm", help="chessboard square (t is in squares)")
    imp.add_argument("--image-size", default="1920x1080", help="camera image WIDTHxHEIGHT [px]")
    imp.add_argument("--not-flipped", action="store_true",
                     help="the files were made from unflipped images")
    imp.add_argument("--method", choices=FIT_METHODS, default="rigid")

    show = sub.add_parser("show", help="print a profile's figures")
    show.add_argument("profile", type=Path)
    return p


def cli(argv: list[str]) -> int:
    """Entry point of ``handsfree calibrate``."""
    args = _parser().parse_args(argv)
    return {"camera": _camera, "plane": _plane, "robot": _robot,
            "import-hands-free": _import, "show": _show}[args.step](args)


def _camera(args) -> int:
    from tqdm import tqdm

    images = load_images(args.images)
    config = CameraCalibrationConfig(max_view_rms_px=args.max_view_rms,
                                     max_edge_width_px=args.max_edge_width)
    session = CalibrationSession(board=args.board)
    refused = []
    with tqdm(total=len(images), desc="finding corners", unit="view", file=sys.stderr) as bar:
        for name, image in images:
            try:
                session.add_view(name, image)
            except CalibrationError as exc:
                refused.append(f"refused {name}: {exc}")
            bar.update(1)
            bar.set_postfix_str(name)
    for line in refused:
        print(line)
    cam = session.calibrate(config)
    print(cam.summary())
    if args.out:
        save_camera(cam, args.out)
        print(f"wrote {args.out}")
    return 0


def _plane(args) -> int:
    camera = load_camera(args.camera)
    base_path = args.profile if args.profile.exists() else args.base
    if not base_path.exists():
        raise ConfigError(f"neither {args.profile} nor the base profile {args.base} exists; "
                          "pass --base with a profile holding the H → W map and W → R fit")
    base = CalibrationProfile.load(base_path)
    reference = base.plane if base_path == args.profile else None
    if args.image is not None:
        if args.board is None:
            raise ConfigError("--image needs --board (e.g. --board charuco:7x5:40mm:30mm)")
        image = read_image(args.image)
        plane = WorkspacePlane.from_board(camera, image, args.board, z_up=not args.board_frame,
                                          near=None if args.camera_moved else reference)
        residual_lines: list[str] = []
    elif args.master_image is not None:
        master = WorkspaceMaster.paper(parse_length_m(args.master_marker))
        image = read_image(args.master_image)
        plane = WorkspacePlane.from_master(camera, image, master)
        ids, centres = master.centres_px(image)
        err = np.linalg.norm(plane.pixel_to_plane(centres) - master.points_for(ids), axis=1)
        residual_lines = [f"{len(ids)} of {len(master.ids)} master markers found; marker "
                          f"centre error on H: mean {err.mean()*1e3:.2f} mm, "
                          f"max {err.max()*1e3:.2f} mm"]
    else:
        rec = Records(args.points)
        uv, xy = rec.pixels("u", "v"), rec.lengths("x", "y")
        plane = WorkspacePlane.from_points(camera, uv, xy)
        back = plane.pixel_to_plane(uv)
        err = np.linalg.norm(back - xy, axis=1)
        residual_lines = ["point        x [mm]   y [mm]   error on H [mm]"] + [
            f"{n:<10} {p[0]*1e3:8.1f} {p[1]*1e3:8.1f} {e*1e3:10.2f}"
            for n, p, e in zip(rec.names(), xy, err)]
    session = CalibrationSession(camera=camera)
    try:
        session.accept_plane(plane, reference=reference, camera_moved=args.camera_moved)
    except TiltedPlaneError as exc:
        raise CalibrationError(f"{exc}; if the camera itself moved, pass --camera-moved. "
                               f"{args.profile} is unchanged") from None
    center = plane.camera_center_h
    print(f"plane from {plane.num_points} points, reprojection RMS {plane.rms_px:.3f} px")
    print(f"camera centre in H: ({center[0]:.3f}, {center[1]:.3f}, {center[2]:.3f}) m, "
          f"{abs(center[2]):.3f} m from the table")
    for line in residual_lines:
        print(line)
    u, v = camera.image_size[0] / 2, camera.image_size[1] / 2
    std = np.sqrt(np.trace(plane.point_covariance(np.array([[u, v]]), 1.0)[0]))
    print(f"predicted error at the image centre with 1 px fingertip noise: {std*1e3:.2f} mm")
    print(_centre_line(session, base, args.keep_offset))
    session.save(args.profile, base, base.name)
    print(f"wrote {args.profile}" + ("" if base_path == args.profile else
                                     f" (H → W and W → R taken from {base_path})"))
    return 0


def _centre_line(session: CalibrationSession, base: CalibrationProfile,
                 keep_offset: bool) -> str:
    """Centre the image's middle on W (the wizard's default for a new plane); what was done."""
    ws = base.workspace
    if keep_offset or ws.affine is not None or ws.bounds_m is None:
        why = ("--keep-offset" if keep_offset else "its H → W map is an affine"
               if ws.affine is not None else "it has no W bounds_m to centre on")
        return f"H → W offset kept from the base profile ({why})"
    x0, y0, x1, y1 = ws.bounds_m
    offset = session.centre(base, np.array([(x0 + x1) / 2, (y0 + y1) / 2]))
    return (f"H → W offset set to ({offset[0]:.4f}, {offset[1]:.4f}) m: the middle of the "
            "image maps to W's centre")


def _robot(args) -> int:
    rec = Records(args.pairs)
    w = rec.lengths("w_x", "w_y")
    r = rec.lengths("r_x", "r_y", "r_z")
    fit = fit_robot_workspace(w, r, method=args.method)
    print(fit.residual_table())
    if not args.dry_run:
        profile = CalibrationProfile.load(args.profile).replace(robot=fit)
        profile.save(args.profile)
        print(f"wrote {args.profile}")
    return 0


def _import(args) -> int:
    try:
        width, height = (int(x) for x in args.image_size.lower().split("x"))
    except ValueError:
        raise ConfigError(f"--image-size must look like 1920x1080, got {args.image_size!r}") \
            from None
    result = import_hands_free(args.folder, square_m=parse_length_m(args.square),
                               image_size=(width, height), flipped=not args.not_flipped,
                               method=args.method)
    cam = result.profile.camera
    print(f"camera: fx {cam.fx:.2f}, fy {cam.fy:.2f}, cx {cam.cx:.2f}, cy {cam.cy:.2f} px"
          + ("" if args.not_flipped else " (converted to unflipped images)"))
    print(f"camera centre {abs(result.profile.plane.camera_center_h[2]):.3f} m from the table")
    if result.second_pose:
        print("ignored entries: " + ", ".join(result.second_pose))
    print(result.report())
    if args.out:
        result.profile.save(args.out)
        print(f"wrote {args.out}")
    return 0


def _show(args) -> int:
    profile = CalibrationProfile.load(args.profile)
    print(f"profile {profile.name or args.profile}")
    print(profile.camera.summary())
    plane = profile.plane
    print(f"plane: {plane.num_points} points, RMS {plane.rms_px:.3f} px, camera "
          f"{abs(plane.camera_center_h[2]):.3f} m from the table")
    ws = profile.workspace
    if ws.affine is not None:
        print(f"H → W: affine {np.round(ws.affine, 5).tolist()}")
    else:
        print(f"H → W: K_s {ws.scale:.4f}, rotation {np.degrees(ws.rotation_rad):.2f}°, offset "
              f"({ws.offset_m[0]:.4f}, {ws.offset_m[1]:.4f}) m")
    print(profile.robot.residual_table())
    return 0
