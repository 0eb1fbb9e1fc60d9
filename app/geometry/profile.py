"""Calibration profiles: one YAML file per set-up holding the whole pixel → R chain.

File layout (schema ``handsfree-calibration``, version 1; lengths in metres, angles in
radians, pixels in px, said again in the file's ``units``)::

    schema: handsfree-calibration
    version: 1
    name: demo
    units: {length: m, angle: rad, image: px}
    camera:
      image_size_px: [1920, 1080]          # width, height
      K_px: [[fx, 0, cx], [0, fy, cy], [0, 0, 1]]
      dist: [k1, k2, p1, p2, k3]
      rms_px: 0.11                          # null when the intrinsics were given
      views: [{name: Image6.png, rms_px: 0.10}, ...]
    plane:                                  # user workspace H, the table
      T_camera_plane: 4×4                   # H → camera, translation in m
      rms_px: 0.3                           # null when given
      pose_covariance: 6×6 or null          # (rotation vector rad, translation m)
    workspace:                              # H → W
      scale: 1.0                            # K_s
      rotation_rad: 0.0
      offset_m: [0.0, 0.0]
      affine: null                          # or 2×3, replaces the similarity
      bounds_m: null                        # or [x_min, y_min, x_max, y_max] on W
    robot:                                  # W → R
      method: rigid                         # rigid | similarity | paper | given
      T_robot_workspace: 4×4
      pairs: {points_w_m: N×3, points_r_m: N×3}

Saving is atomic (temporary file, fsync, rename); the previous file is kept as ``.bak``.
An existing file that does not validate is never overwritten.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from app.durable import replace_durably
from app.errors import HandsFreeError, InvalidInputError, ProfileError
from app.geometry.camera import CameraCalibration
from app.geometry.plane import WorkspacePlane
from app.geometry.robot_fit import FIT_METHODS, RobotFit, fit_robot_workspace
from app.geometry.workspace_map import WorkspaceMap
from app.transform import Transform

SCHEMA = "handsfree-calibration"
SCHEMA_VERSION = 1
UNITS = {"length": "m", "angle": "rad", "image": "px"}


@dataclass(frozen=True)
class CalibrationProfile:
    """Everything needed to map a pixel to a robot position.

    camera: intrinsics. plane: the table H seen by that camera (``plane.camera`` must be
    the same intrinsics). workspace: H → W map. robot: W → R transform and its pairs.
    name: a short label of the set-up.
    """

    camera: CameraCalibration
    plane: WorkspacePlane
    workspace: WorkspaceMap
    robot: RobotFit
    name: str = ""

    def __post_init__(self) -> None:
        if not (np.allclose(self.plane.camera.K, self.camera.K)
                and np.allclose(self.plane.camera.dist, self.camera.dist)
                and self.plane.camera.image_size == self.camera.image_size):
            raise InvalidInputError("the plane was estimated with other intrinsics than the "
                                    "profile's camera; re-estimate the plane with this camera")

    def replace(self, **changes) -> CalibrationProfile:
        """A copy with some fields changed (e.g. ``workspace=…``)."""
        return dataclasses.replace(self, **changes)

    @classmethod
    def synthetic(cls, K: np.ndarray, image_size: tuple[int, int], T_camera_plane: np.ndarray,
                  T_robot_workspace: np.ndarray, *, dist: np.ndarray | None = None,
                  workspace: WorkspaceMap | None = None, name: str = "synthetic"
                  ) -> CalibrationProfile:
        """A profile from known values, with no measurements behind it.

        K: (3, 3) camera matrix [px]; image_size: (width, height) [px]; T_camera_plane:
        (4, 4) H → C [m] (see :func:`app.geometry.look_at`); T_robot_workspace: (4, 4)
        W → R [m]; dist: (5,) distortion, zeros by default; workspace: H → W map, identity
        by default (set ``WorkspaceMap(scale=K_s, …)`` for the paper's K_s).
        """
        camera = CameraCalibration(K=K, dist=np.zeros(5) if dist is None else dist,
                                   image_size=image_size)
        return cls(camera=camera, plane=WorkspacePlane.from_pose(camera, T_camera_plane),
                   workspace=workspace or WorkspaceMap(),
                   robot=RobotFit.from_transform(T_robot_workspace), name=name)

    # --- files ---------------------------------------------------------------------------

    def to_dict(self) -> dict[str, Any]:
        """The YAML document as plain Python data (see the module docstring)."""
        cam, plane, ws, robot = self.camera, self.plane, self.workspace, self.robot
        return {
            "schema": SCHEMA,
            "version": SCHEMA_VERSION,
            "name": self.name,
            "units": dict(UNITS),
            "camera": _camera_dict(cam),
            "plane": {
                "T_camera_plane": _list(plane.T_camera_plane),
                "rms_px": _num(plane.rms_px),
                "num_points": int(plane.num_points),
                "pose_covariance": None if plane.pose_covariance is None
                else _list(plane.pose_covariance),
            },
            "workspace": {
                "scale": ws.scale,
                "rotation_rad": ws.rotation_rad,
                "offset_m": list(ws.offset_m),
                "affine": None if ws.affine is None else _list(ws.affine),
                "bounds_m": None if ws.bounds_m is None else list(ws.bounds_m),
            },
            "robot": {
                "method": robot.method,
                "T_robot_workspace": _list(robot.T_robot_workspace),
                "pairs": {"points_w_m": _list(robot.points_w),
                          "points_r_m": _list(robot.points_r)},
            },
        }

    def save(self, path: str | Path) -> Path:
        """Write the profile atomically; the previous file becomes ``<path>.bak``.

        Raises :class:`ProfileError` (and writes nothing) when a file already at ``path``
        does not load: it may be someone's only calibration, so it is left for the user.
        """
        text = yaml.safe_dump(self.to_dict(), sort_keys=False, default_flow_style=None,
                              width=100)
        CalibrationProfile.from_dict(yaml.safe_load(text), source="the profile being saved")
        return _atomic_write(Path(path), text, CalibrationProfile.load,
                             f"Hands-Free calibration profile ({SCHEMA} v{SCHEMA_VERSION})")

    @classmethod
    def load(cls, path: str | Path) -> CalibrationProfile:
        """Read and validate a profile; :class:`ProfileError` names the failing field."""
        path = Path(path)
        try:
            text = path.read_text(encoding="utf-8")
        except FileNotFoundError:
            raise ProfileError(f"calibration profile {path} does not exist") from None
        except OSError as exc:
            raise ProfileError(f"cannot read calibration profile {path}: {exc}") from exc
        try:
            data = yaml.safe_load(text)
        except yaml.YAMLError as exc:
            raise ProfileError(f"{path} is not valid YAML: {exc}") from exc
        return cls.from_dict(data, source=str(path))

    @classmethod
    def from_dict(cls, data: Any, *, source: str = "profile") -> CalibrationProfile:
        """Validate a parsed YAML document and build the profile."""
        v = _Validator(source)
        if not isinstance(data, dict):
            raise ProfileError(f"{source}: expected a mapping at the top level, got "
                               f"{type(data).__name__}")
        if data.get("schema") != SCHEMA:
            raise ProfileError(f"{source}: field 'schema' must be {SCHEMA!r}, got "
                               f"{data.get('schema')!r}")
        if data.get("version") != SCHEMA_VERSION:
            raise ProfileError(f"{source}: field 'version' is {data.get('version')!r}; this "
                               f"version of Hands-Free reads version {SCHEMA_VERSION}")
        units = v.section(data, "units")
        for key, unit in UNITS.items():
            if units.get(key) != unit:
                raise ProfileError(f"{source}: field 'units.{key}' must be {unit!r}, got "
                                   f"{units.get(key)!r}")
        camera = _camera_from(v, data)
        plane_d = v.section(data, "plane")
        T_cp = v.array(plane_d, "plane.T_camera_plane", (4, 4))
        v.rotation(T_cp[:3, :3], "plane.T_camera_plane")
        cov = plane_d.get("pose_covariance")
        plane = v.build("plane", lambda: WorkspacePlane(
            camera=camera, T_camera_plane=T_cp,
            rms_px=v.optional_number(plane_d, "plane.rms_px"),
            pose_covariance=None if cov is None else v.array(plane_d, "plane.pose_covariance",
                                                             (6, 6)),
            num_points=int(plane_d.get("num_points") or 0)))
        ws_d = v.section(data, "workspace")
        affine = ws_d.get("affine")
        bounds = ws_d.get("bounds_m")
        workspace = v.build("workspace", lambda: WorkspaceMap(
            scale=v.number(ws_d, "workspace.scale"),
            rotation_rad=v.number(ws_d, "workspace.rotation_rad"),
            offset_m=tuple(v.array(ws_d, "workspace.offset_m", (2,))),
            affine=None if affine is None else v.array(ws_d, "workspace.affine", (2, 3)),
            bounds_m=None if bounds is None
            else tuple(v.array(ws_d, "workspace.bounds_m", (4,)))))
        robot_d = v.section(data, "robot")
        method = robot_d.get("method")
        if method not in FIT_METHODS + ("given",):
            raise ProfileError(f"{source}: field 'robot.method' is {method!r}; valid choices: "
                               + ", ".join(FIT_METHODS + ("given",)))
        T_rw = v.array(robot_d, "robot.T_robot_workspace", (4, 4))
        scale = np.cbrt(np.linalg.det(T_rw[:3, :3]))
        v.rotation(T_rw[:3, :3] / scale if scale > 0 else T_rw[:3, :3], "robot.T_robot_workspace")
        pairs = robot_d.get("pairs") or {}
        if not isinstance(pairs, dict):
            raise v.fail("robot.pairs", "must be a mapping with points_w_m and points_r_m")
        pw = v.array(pairs, "robot.pairs.points_w_m", (None, 3), empty_ok=True)
        pr = v.array(pairs, "robot.pairs.points_r_m", (len(pw), 3), empty_ok=True)
        if len(pw) and method != "given":
            robot = v.build("robot", lambda: _refit_keep(pw, pr, method, T_rw))
        else:
            robot = v.build("robot", lambda: RobotFit(T_robot_workspace=T_rw, method=method,
                                                      points_w=pw, points_r=pr))
        return v.build("profile", lambda: cls(camera=camera, plane=plane, workspace=workspace,
                                              robot=robot, name=str(data.get("name") or "")))


CAMERA_SCHEMA = "handsfree-camera"


def save_camera(camera: CameraCalibration, path: str | Path) -> Path:
    """Write intrinsics alone (``handsfree calibrate camera --out``), atomically, with a
    ``.bak`` of the previous file; same ``camera`` section as a profile."""
    data = {"schema": CAMERA_SCHEMA, "version": SCHEMA_VERSION, "units": dict(UNITS),
            "camera": _camera_dict(camera)}
    text = yaml.safe_dump(data, sort_keys=False, default_flow_style=None, width=100)
    return _atomic_write(Path(path), text, load_camera,
                         f"Hands-Free camera intrinsics ({CAMERA_SCHEMA} v{SCHEMA_VERSION})")


def load_camera(path: str | Path) -> CameraCalibration:
    """Intrinsics from a camera file or from the ``camera`` section of a profile."""
    path = Path(path)
    try:
        data = yaml.safe_load(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise ProfileError(f"camera file {path} does not exist") from None
    except (OSError, yaml.YAMLError) as exc:
        raise ProfileError(f"cannot read camera file {path}: {exc}") from exc
    if isinstance(data, dict) and data.get("schema") == SCHEMA:
        return CalibrationProfile.from_dict(data, source=str(path)).camera
    if not isinstance(data, dict) or data.get("schema") != CAMERA_SCHEMA:
        raise ProfileError(f"{path}: field 'schema' must be {CAMERA_SCHEMA!r} or {SCHEMA!r}")
    if data.get("version") != SCHEMA_VERSION:
        raise ProfileError(f"{path}: field 'version' is {data.get('version')!r}; this "
                           f"version of Hands-Free reads version {SCHEMA_VERSION}")
    return _camera_from(_Validator(str(path)), data)


def _camera_dict(cam: CameraCalibration) -> dict[str, Any]:
    return {
        "image_size_px": list(cam.image_size),
        "K_px": _list(cam.K),
        "dist": _list(cam.dist),
        "rms_px": _num(cam.rms),
        "views": [{"name": n, "rms_px": float(e)} for n, e in zip(cam.view_names, cam.per_view)],
    }


def _camera_from(v: _Validator, data: dict) -> CameraCalibration:
    cam_d = v.section(data, "camera")
    size = v.array(cam_d, "camera.image_size_px", (2,))
    views = cam_d.get("views") or []
    if not isinstance(views, list) or not all(isinstance(x, dict) for x in views):
        raise v.fail("camera.views", "must be a list of {name, rms_px}")
    return v.build("camera", lambda: CameraCalibration(
        K=v.array(cam_d, "camera.K_px", (3, 3)),
        dist=v.array(cam_d, "camera.dist", (5,)),
        image_size=(int(size[0]), int(size[1])),
        rms=v.optional_number(cam_d, "camera.rms_px"),
        per_view=np.array([float(x.get("rms_px", np.nan)) for x in views]),
        view_names=tuple(str(x.get("name", "")) for x in views)))


def _atomic_write(path: Path, text: str, loader, title: str) -> Path:
    """Crash-safe write keeping ``.bak`` (:func:`app.durable.replace_durably`); never
    replaces a file ``loader`` rejects."""
    if path.exists():
        try:
            loader(path)
        except ProfileError as exc:
            raise ProfileError(f"refusing to overwrite {path}: the file there does not "
                               f"load ({exc}); move it away first") from exc
    return replace_durably(path, f"# {title}; lengths in m, angles in rad, image in px\n"
                                 + text)


def _refit_keep(pw: np.ndarray, pr: np.ndarray, method: str, T: np.ndarray) -> RobotFit:
    """Quality figures recomputed from the stored pairs; the stored transform is kept."""
    fit = fit_robot_workspace(pw, pr, method)
    residuals = np.linalg.norm(Transform(T).apply(pw) - pr, axis=1)
    return RobotFit(T_robot_workspace=T, method=method, points_w=pw, points_r=pr,
                    residuals_m=residuals, loo_errors_m=fit.loo_errors_m)


class _Validator:
    """Field checks whose errors name the field and the file."""

    def __init__(self, source: str) -> None:
        self.source = source

    def fail(self, field: str, message: str) -> ProfileError:
        return ProfileError(f"{self.source}: field '{field}' {message}")

    def section(self, data: dict, name: str) -> dict:
        value = data.get(name)
        if not isinstance(value, dict):
            raise self.fail(name, "is missing or not a mapping")
        return value

    def array(self, data: dict, field: str, shape: tuple, empty_ok: bool = False) -> np.ndarray:
        raw = data.get(field.rsplit(".", 1)[-1])
        if raw is None and empty_ok:
            raw = []
        if raw is None:
            raise self.fail(field, "is missing")
        try:
            arr = np.asarray(raw, dtype=np.float64)
        except (TypeError, ValueError):
            raise self.fail(field, f"must be numbers of shape {_shape(shape)}") from None
        if arr.size == 0 and empty_ok:
            arr = arr.reshape(0, *shape[1:])
        if arr.ndim != len(shape) or any(s is not None and a != s
                                         for a, s in zip(arr.shape, shape)):
            raise self.fail(field, f"must have shape {_shape(shape)}, got {arr.shape}")
        if not np.all(np.isfinite(arr)):
            raise self.fail(field, "contains NaN or infinite values")
        return arr

    def number(self, data: dict, field: str) -> float:
        raw = data.get(field.rsplit(".", 1)[-1])
        if isinstance(raw, bool) or not isinstance(raw, (int, float)) or not np.isfinite(raw):
            raise self.fail(field, f"must be a finite number, got {raw!r}")
        return float(raw)

    def optional_number(self, data: dict, field: str) -> float:
        raw = data.get(field.rsplit(".", 1)[-1])
        return float("nan") if raw is None else self.number(data, field)

    def rotation(self, R: np.ndarray, field: str) -> None:
        if not np.allclose(R @ R.T, np.eye(3), atol=1e-6):
            raise self.fail(field, "has a rotation block that is not orthonormal")
        if abs(np.linalg.det(R) - 1.0) > 1e-6:
            raise self.fail(field, f"has det R = {np.linalg.det(R):+.6f}; must be +1 (a "
                            "rotation, not a reflection)")

    def build(self, field: str, make):
        try:
            return make()
        except ProfileError:
            raise
        except (HandsFreeError, TypeError, ValueError) as exc:
            raise self.fail(field, f"is invalid: {exc}") from exc


def _shape(shape: tuple) -> str:
    return "(" + ", ".join("N" if s is None else str(s) for s in shape) + ")"


def _list(a: np.ndarray) -> list:
    return np.asarray(a, dtype=np.float64).tolist()


def _num(x: float) -> float | None:
    return None if not np.isfinite(x) else float(x)
