"""``handsfree evaluate``: the paper's Tables I–III from recorded correspondences.

Inputs are CSV files (see :mod:`app.geometry.records` for the header convention):

- Table I, E_H (pixel → table): ``--master-image``, a photo of the printed workspace master
  (``handsfree board``) lying at H: its marker centres are found and mapped with
  ``--profile``; or ``--plane-points``, one row per marker: ``point, x_mm, y_mm`` (true
  position T on H) and either ``u_px, v_px`` (its image position, mapped with
  ``--profile``) or ``a_x_mm, a_y_mm`` (an already mapped A).
- Table II, E_sk (fingertip detection): ``--skeleton``, one row per frame:
  ``point, t_u_px, t_v_px`` (annotated fingertip T) and ``a_u_px, a_v_px`` (detected A).
- Table III, E_W (robot workspace): E_W^a from W → R pairs, ``--robot-pairs`` (columns as
  for ``handsfree calibrate robot``; evaluated with the profile's transform) or else the
  profile's own pairs; E_W^b from ``--robot-positions``, one row per trial:
  ``point, t_x_mm, t_y_mm`` (commanded position on W) and ``a_x_mm, a_y_mm`` (measured).

Errors are T − A (E_W: |T − A|), per axis; summaries are the mean and the population
standard deviation per axis, as the paper reports them.
"""

from __future__ import annotations

import argparse
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from app.errors import CalibrationError, ConfigError
from app.geometry.board import parse_length_m
from app.geometry.camera import read_image
from app.geometry.master import WorkspaceMaster
from app.geometry.profile import CalibrationProfile
from app.geometry.records import Records


@dataclass(frozen=True)
class ErrorTable:
    """A table of per-point figures and its per-axis summary.

    title: what the table measures. unit: "mm" or "px".
    columns: header of each value column. names: (N,) point names. values: (N, C).
    summary: rows (label, (C,) values) printed under the table (NaN cells are blank).
    """

    title: str
    unit: str
    columns: tuple[str, ...]
    names: tuple[str, ...]
    values: np.ndarray
    summary: tuple[tuple[str, np.ndarray], ...]

    def markdown(self) -> str:
        """The table in Markdown, values with two decimals."""
        head = "| point | " + " | ".join(f"{c} [{self.unit}]" for c in self.columns) + " |"
        lines = [f"**{self.title}**", "", head, "|---" * (len(self.columns) + 1) + "|"]
        for name, row in zip(self.names, self.values):
            lines.append(f"| {name} | " + " | ".join(_cell(v) for v in row) + " |")
        for label, row in self.summary:
            lines.append(f"| *{label}* | " + " | ".join(_cell(v) for v in row) + " |")
        return "\n".join(lines)


def _cell(v: float) -> str:
    return "" if not np.isfinite(v) else f"{v:.2f}"


def _mean_std_rows(values: np.ndarray, error_cols: list[int]) -> tuple:
    mean, std = np.full(values.shape[1], np.nan), np.full(values.shape[1], np.nan)
    mean[error_cols] = values[:, error_cols].mean(axis=0)
    std[error_cols] = values[:, error_cols].std(axis=0)
    return ("mean", mean), ("std", std)


def table_plane(true_xy_m: np.ndarray, actual_xy_m: np.ndarray, names: list[str]) -> ErrorTable:
    """Table I: true T (N, 2) and mapped A (N, 2) table positions in [m] → E_H = T − A."""
    T, A = np.asarray(true_xy_m) * 1e3, np.asarray(actual_xy_m) * 1e3
    values = np.column_stack([T, A, T - A])
    return ErrorTable("Table I — E_H: true T, mapped A and error T − A on the table", "mm",
                      ("T x", "T y", "A x", "A y", "E_H x", "E_H y"), tuple(names), values,
                      _mean_std_rows(values, [4, 5]))


def table_master_image(profile: CalibrationProfile, master: WorkspaceMaster,
                       image_bgr: np.ndarray) -> ErrorTable:
    """Table I from one image of the workspace master: T its printed marker centres, A the
    centres found in the image mapped through the profile's plane."""
    ids, centres = master.centres_px(image_bgr)
    if len(ids) == 0:
        raise CalibrationError("no workspace-master marker found in the image")
    order = np.argsort(ids)
    ids, centres = ids[order], centres[order]
    names = [f"P{int(np.flatnonzero(master.ids == i)[0])}" for i in ids]
    return table_plane(master.points_for(ids), profile.plane.pixel_to_plane(centres), names)


def table_skeleton(names: list[str], true_px: np.ndarray, detected_px: np.ndarray) -> ErrorTable:
    """Table II: per frame annotated T (N, 2) and detected A (N, 2) in [px], grouped by point.

    Per point: mean T, mean A, mean error Ē_sk = mean(T − A) and its σ over the frames;
    summary: the mean over points of Ē_sk and of σE_sk per axis.
    """
    T, A = np.asarray(true_px, dtype=np.float64), np.asarray(detected_px, dtype=np.float64)
    order = list(dict.fromkeys(names))
    rows = []
    for point in order:
        k = np.array([n == point for n in names])
        e = T[k] - A[k]
        rows.append(np.concatenate([T[k].mean(0), A[k].mean(0), e.mean(0), e.std(0)]))
    values = np.array(rows)
    mean = np.full(8, np.nan)
    mean[4:] = values[:, 4:].mean(axis=0)
    frames = len(names) / max(len(order), 1)
    return ErrorTable(f"Table II — E_sk: fingertip annotated T vs detected A "
                      f"({len(order)} points, {frames:.1f} frames each)", "px",
                      ("T x", "T y", "A x", "A y", "Ē_sk x", "Ē_sk y", "σE_sk x", "σE_sk y"),
                      tuple(order), values, (("mean", mean),))


def table_robot_calibration(profile: CalibrationProfile, points_w: np.ndarray | None = None,
                            points_r: np.ndarray | None = None,
                            names: list[str] | None = None) -> ErrorTable:
    """Table III, E_W^a: |T − A| per W axis, T the robot position measured at a marker and
    A = T_robot_workspace · P_W (eq. 8). Pairs: given ones, or the profile's own."""
    fit = profile.robot
    w = fit.points_w if points_w is None else np.column_stack([points_w, np.zeros(len(points_w))])
    r = fit.points_r if points_r is None else np.asarray(points_r)
    if len(w) == 0:
        raise ConfigError("the profile holds no W → R pairs; pass --robot-pairs")
    predicted = fit.workspace_to_robot(w)
    R = fit.T_robot_workspace[:3, :3] / fit.scale
    diff_w = (r - predicted) @ R  # into W's axes
    values = np.abs(diff_w[:, :2]) * 1e3
    names = names or [f"P{i}" for i in range(len(w))]
    source = "given pairs" if points_w is not None else "the profile's own pairs"
    return ErrorTable(f"Table III — E_W^a: |T − A| along W's axes, {source} "
                      f"({fit.method} fit)", "mm", ("E_W^a x", "E_W^a y"), tuple(names), values,
                      _mean_std_rows(values, [0, 1]))


def table_robot_positions(names: list[str], commanded_m: np.ndarray,
                          measured_m: np.ndarray) -> ErrorTable:
    """Table III, E_W^b: per point the mean over trials of |T − A| per axis and its σ."""
    T, A = np.asarray(commanded_m), np.asarray(measured_m)
    order = list(dict.fromkeys(names))
    rows = []
    for point in order:
        k = np.array([n == point for n in names])
        e = np.abs(T[k] - A[k]) * 1e3
        rows.append(np.concatenate([e.mean(0), e.std(0)]))
    values = np.array(rows)
    mean = values.mean(axis=0)
    return ErrorTable("Table III — E_W^b: commanded T vs reached A on W, mean over trials",
                      "mm", ("E_W^b x", "E_W^b y", "σE_W^b x", "σE_W^b y"), tuple(order), values,
                      (("mean", mean),))


def cli(argv: list[str]) -> int:
    """Entry point of ``handsfree evaluate``."""
    p = argparse.ArgumentParser(prog="handsfree evaluate", description=__doc__.split("\n\n")[0],
                                epilog="File formats: see app/geometry/evaluate.py.")
    p.add_argument("--profile", type=Path, help="calibration profile (needed for pixels and "
                                                "for Table III)")
    p.add_argument("--master-image", type=Path,
                   help="Table I from a photo of the printed workspace master (needs --profile)")
    p.add_argument("--master-marker", default="40mm",
                   help="marker side of that master (default 40mm, as handsfree board prints)")
    p.add_argument("--plane-points", type=Path, help="Table I input CSV")
    p.add_argument("--skeleton", type=Path, help="Table II input CSV")
    p.add_argument("--robot-pairs", type=Path, help="Table III (E_W^a) pairs CSV")
    p.add_argument("--robot-positions", type=Path, help="Table III (E_W^b) trials CSV")
    args = p.parse_args(argv)
    if not any([args.profile, args.plane_points, args.skeleton, args.robot_positions]):
        p.error("give --profile and/or at least one of --plane-points, --skeleton, "
                "--robot-positions")
    profile = CalibrationProfile.load(args.profile) if args.profile else None
    tables = []
    if args.master_image:
        if profile is None:
            raise ConfigError("--master-image needs --profile to map the marker pixels")
        master = WorkspaceMaster.paper(parse_length_m(args.master_marker))
        tables.append(table_master_image(profile, master, read_image(args.master_image)))
    if args.plane_points:
        rec = Records(args.plane_points)
        true = rec.lengths("x", "y")
        if rec.has("u") and rec.has("v"):
            if profile is None:
                raise ConfigError("--plane-points has pixel columns u_px, v_px: pass --profile "
                                  "to map them onto the table")
            actual = profile.plane.pixel_to_plane(rec.pixels("u", "v"))
        else:
            actual = rec.lengths("a_x", "a_y")
        tables.append(table_plane(true, actual, rec.names()))
    if args.skeleton:
        rec = Records(args.skeleton)
        tables.append(table_skeleton(rec.names(), rec.pixels("t_u", "t_v"),
                                     rec.pixels("a_u", "a_v")))
    if profile is not None:
        if args.robot_pairs:
            rec = Records(args.robot_pairs)
            tables.append(table_robot_calibration(profile, rec.lengths("w_x", "w_y"),
                                                  rec.lengths("r_x", "r_y", "r_z"), rec.names()))
        elif len(profile.robot.points_w):
            tables.append(table_robot_calibration(profile))
    elif args.robot_pairs:
        raise ConfigError("--robot-pairs needs --profile (its W → R transform is evaluated)")
    if args.robot_positions:
        rec = Records(args.robot_positions)
        tables.append(table_robot_positions(rec.names(), rec.lengths("t_x", "t_y"),
                                            rec.lengths("a_x", "a_y")))
    if not tables:
        raise ConfigError("nothing to evaluate: the profile has no W → R pairs and no input "
                          "files were given")
    print("\n\n".join(t.markdown() for t in tables))
    return 0
