"""Import of the original Hands-Free calibration files (the ROS system of Nuzzi et al.).

``camera_calibration.yaml``: a YAML list of one-key maps ``K`` (3×3), ``D`` (1×5), ``R``
(3×3, or a 3-element rotation vector), ``t`` (3, in chessboard squares) and ``Rd``, ``td``
(a second pose the original stored; read and reported, not used). The original flipped its
images vertically before calibrating, so by default the intrinsics and pose are converted
to the unflipped image: ``cy → (height − 1) − cy``, ``p1 → −p1``, and the pose is
conjugated by diag(1, −1, 1) (H's y-axis flips with it, so the H → W map gets a reflection
that keeps every W point where the original put it).

``robot_workspace_calibration.yaml``: written by the original, like the camera file, as a
YAML list of one-key maps (a plain mapping is read too): ``Master`` (13 × [x, y] in [cm]
on W, origin at the bottom-left marker; converted to [m]), ``Robot`` (13 × [x, y, z] in
[m], the Sawyer's tool positions at those markers, robot base frame) and ``Calibration``
(3×3, the original's own 2-D fit, eq. 5).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import cv2
import numpy as np
import yaml

from app.errors import ConfigError, ProfileError, choices_message
from app.geometry.camera import CameraCalibration
from app.geometry.plane import WorkspacePlane
from app.geometry.profile import CalibrationProfile
from app.geometry.robot_fit import FIT_METHODS, RobotFit, fit_robot_workspace
from app.geometry.workspace_map import WorkspaceMap

CAMERA_FILE = "camera_calibration.yaml"
ROBOT_FILE = "robot_workspace_calibration.yaml"


@dataclass(frozen=True)
class OriginalMatrixFit:
    """How the original 3×3 ``Calibration`` matrix explains the pairs.

    convention: the reading that fits best, in words.
    residuals_m: (N,) x-y distance in [m] between the robot points and the matrix's map.
    """

    convention: str
    residuals_m: np.ndarray

    @property
    def rms_m(self) -> float:
        """RMS of ``residuals_m`` in [m]."""
        return float(np.sqrt(np.mean(self.residuals_m ** 2)))


@dataclass(frozen=True)
class HandsFreeImport:
    """The result of importing one original set-up.

    profile: the new profile (refitted W → R with ``method``).
    fits: every W → R method refitted to the same pairs, for comparison.
    original: how the original ``Calibration`` matrix fits (None when it is absent).
    second_pose: the unused ``Rd``/``td`` entries as read, or None.
    """

    profile: CalibrationProfile
    fits: dict[str, RobotFit]
    original: OriginalMatrixFit | None
    second_pose: dict[str, Any] | None

    def report(self) -> str:
        """The residual table of every method, per pair, in [mm]."""
        fit = self.profile.robot
        names = list(self.fits)
        head = "  #    W x [mm]  W y [mm] " + "".join(f"{n:>11}" for n in names)
        if self.original is not None:
            head += f"{'original':>11}"
        lines = [f"W → R residuals per pair [mm] (profile uses {fit.method})", head]
        for i, w in enumerate(fit.points_w):
            row = f"{i:3d} {w[0] * 1e3:10.1f}{w[1] * 1e3:10.1f} "
            row += "".join(f"{self.fits[n].residuals_m[i] * 1e3:11.2f}" for n in names)
            if self.original is not None:
                row += f"{self.original.residuals_m[i] * 1e3:11.2f}"
            lines.append(row)
        rms = "RMS         " + " " * 9 + "".join(f"{self.fits[n].rms_m * 1e3:11.2f}" for n in names)
        if self.original is not None:
            rms += f"{self.original.rms_m * 1e3:11.2f}"
        lines.append(rms)
        loo = "LOO RMS     " + " " * 9 + "".join(
            f"{np.sqrt(np.nanmean(self.fits[n].loo_errors_m ** 2)) * 1e3:11.2f}" for n in names)
        lines.append(loo)
        if self.original is not None:
            lines.append(f"original matrix read as: {self.original.convention} "
                         "(x-y residuals only: it has no z)")
        outliers = fit.outliers.tolist()
        lines.append(f"outliers (> 3× median residual): {outliers if outliers else 'none'}")
        return "\n".join(lines)


def import_hands_free(folder: str | Path, *, square_m: float = 0.025,
                      image_size: tuple[int, int] = (1920, 1080), flipped: bool = True,
                      method: str = "rigid", name: str = "hands-free import") -> HandsFreeImport:
    """Read the two original files from ``folder`` and build a profile.

    square_m: chessboard square in [m] (the original ``t`` is in squares).
    image_size: (width, height) in [px] of the camera images (Kinect v2: 1920×1080).
    flipped: the original calibrated vertically flipped images (convert them back).
    method: W → R fit of the new profile, one of :data:`FIT_METHODS`.
    """
    folder = Path(folder)
    cam_data = _read_yaml(folder / CAMERA_FILE)
    robot_data = _read_yaml(folder / ROBOT_FILE)
    entries = _one_key_maps(cam_data, folder / CAMERA_FILE, "K, D, R, t, Rd, td")

    K = _matrix(entries, "K", (3, 3), CAMERA_FILE)
    D = _matrix(entries, "D", None, CAMERA_FILE).ravel()
    if D.size not in (4, 5):
        raise ProfileError(f"{CAMERA_FILE}: field 'D' must hold 4 or 5 values, got {D.size}")
    D = np.append(D, np.zeros(5 - D.size))
    R = _rotation(_matrix(entries, "R", None, CAMERA_FILE))
    t = _matrix(entries, "t", None, CAMERA_FILE).ravel()
    if t.size != 3:
        raise ProfileError(f"{CAMERA_FILE}: field 't' must hold 3 values, got {t.size}")
    t = t * square_m
    reflect_h = np.eye(2)
    if flipped:
        F = np.diag([1.0, -1.0, 1.0])
        K = K.copy()
        K[1, 2] = (image_size[1] - 1) - K[1, 2]
        D = D * [1.0, 1.0, -1.0, 1.0, 1.0]
        R, t = F @ R @ F, F @ t
        reflect_h = np.diag([1.0, -1.0])
    camera = CameraCalibration(K=K, dist=D, image_size=image_size)
    T_camera_plane = np.eye(4)
    T_camera_plane[:3, :3] = R
    T_camera_plane[:3, 3] = t
    plane = WorkspacePlane.from_pose(camera, T_camera_plane)
    workspace = WorkspaceMap() if not flipped else WorkspaceMap(
        affine=np.column_stack([reflect_h, np.zeros(2)]))

    robot_data = _one_key_maps(robot_data, folder / ROBOT_FILE, "Master, Robot, Calibration")
    master = _array(robot_data, "Master", (None, 2), ROBOT_FILE) / 100.0
    robot = _array(robot_data, "Robot", (len(master), 3), ROBOT_FILE)
    if method not in FIT_METHODS:
        raise ConfigError(choices_message("fit method", method, FIT_METHODS))
    fits = {m: fit_robot_workspace(master, robot, m) for m in FIT_METHODS}
    original = None
    if robot_data.get("Calibration") is not None:
        M = _array(robot_data, "Calibration", (3, 3), ROBOT_FILE)
        original = _explain_original(M, master, robot)
    second: dict[str, Any] | None = {k: entries[k] for k in ("Rd", "td") if k in entries} or None
    profile = CalibrationProfile(camera=camera, plane=plane, workspace=workspace,
                                 robot=fits[method], name=name)
    return HandsFreeImport(profile=profile, fits=fits, original=original, second_pose=second)


def _explain_original(M: np.ndarray, w_m: np.ndarray, r_m: np.ndarray) -> OriginalMatrixFit:
    """Try the readings of eq. 4–8 the original code may have used; keep the best."""
    readings = []
    for w_scale, w_unit in ((1.0, "m"), (100.0, "cm")):
        for r_scale, r_unit in ((1.0, "m"), (100.0, "cm")):
            w = np.column_stack([w_m * w_scale, np.ones(len(w_m))])
            r_xy = r_m[:, :2] * r_scale
            forward = (w @ M.T)[:, :2]
            readings.append((f"P_R = M·P_W (W in {w_unit}, R in {r_unit})",
                             np.linalg.norm(forward - r_xy, axis=1) / r_scale))
            try:
                Minv = np.linalg.inv(M)
            except np.linalg.LinAlgError:
                continue
            backward = (w @ Minv.T)[:, :2]
            readings.append((f"P_W = M·P_R (W in {w_unit}, R in {r_unit})",
                             np.linalg.norm(backward - r_xy, axis=1) / r_scale))
    convention, residuals = min(readings, key=lambda item: float(np.mean(item[1] ** 2)))
    return OriginalMatrixFit(convention=convention, residuals_m=residuals)


def _read_yaml(path: Path) -> Any:
    try:
        return yaml.safe_load(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise ProfileError(f"{path} not found; the folder must hold {CAMERA_FILE} and "
                           f"{ROBOT_FILE}") from None
    except yaml.YAMLError as exc:
        raise ProfileError(f"{path} is not valid YAML: {exc}") from exc


def _one_key_maps(data: Any, path: Path, keys: str) -> dict[str, Any]:
    """The entries of the original's list of one-key maps (or of a plain mapping)."""
    if isinstance(data, dict):
        return data
    if not isinstance(data, list) or not all(isinstance(x, dict) and len(x) == 1 for x in data):
        raise ProfileError(f"{path}: expected a YAML list of one-key maps ({keys}), as the "
                           "original Hands-Free writes it, or a mapping with those keys")
    entries: dict[str, Any] = {}
    for item in data:
        for key, value in item.items():
            if key in entries:
                raise ProfileError(f"{path}: field {key!r} appears twice")
            entries[key] = value
    return entries


def _matrix(entries: dict, key: str, shape: tuple | None, source: str) -> np.ndarray:
    if key not in entries:
        raise ProfileError(f"{source}: field {key!r} is missing")
    value = entries[key]
    if isinstance(value, dict) and "data" in value:  # OpenCV-style {rows, cols, data}
        value = np.reshape(value["data"], (value.get("rows", -1), value.get("cols", -1)))
    try:
        arr = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError):
        raise ProfileError(f"{source}: field {key!r} must hold numbers") from None
    if shape is not None and arr.shape != shape:
        raise ProfileError(f"{source}: field {key!r} must have shape {shape}, got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ProfileError(f"{source}: field {key!r} contains NaN or infinite values")
    return arr


def _array(data: dict, key: str, shape: tuple, source: str) -> np.ndarray:
    arr = _matrix(data, key, None, source)
    if arr.ndim != len(shape) or any(s is not None and a != s for a, s in zip(arr.shape, shape)):
        want = "(" + ", ".join("N" if s is None else str(s) for s in shape) + ")"
        raise ProfileError(f"{source}: field {key!r} must have shape {want}, got {arr.shape}")
    return arr


def _rotation(R: np.ndarray) -> np.ndarray:
    if R.size == 3:
        R = cv2.Rodrigues(R.reshape(3, 1))[0]
    if R.shape != (3, 3):
        raise ProfileError(f"{CAMERA_FILE}: field 'R' must be 3×3 or a 3-element rotation "
                           f"vector, got shape {R.shape}")
    if not np.allclose(R @ R.T, np.eye(3), atol=1e-4) or np.linalg.det(R) < 0:
        raise ProfileError(f"{CAMERA_FILE}: field 'R' is not a rotation (det "
                           f"{np.linalg.det(R):+.4f})")
    U, _, Vt = np.linalg.svd(R)  # re-orthonormalise the printed, rounded values
    return U @ Vt
