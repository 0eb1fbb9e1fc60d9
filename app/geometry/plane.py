"""The user workspace H: the table plane seen by a calibrated camera.

H frame: origin and x, y axes on the table (z = 0 is the table), z = x × y; lengths in
[m]. ``T_camera_plane`` (4, 4) maps H coordinates into the camera frame C (x right, y down,
z forward). A pixel maps to H exactly: undistort, cast the ray, intersect it with z = 0.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from app.checks import finite_matrix
from app.errors import CalibrationError, InvalidInputError
from app.geometry.board import Board
from app.geometry.camera import CameraCalibration
from app.geometry.master import WorkspaceMaster
from app.transform import Transform

_MIN_POINTS = 4


@dataclass(frozen=True)
class WorkspacePlane:
    """The table plane H as seen by ``camera``.

    camera: the intrinsics the pose was estimated with.
    T_camera_plane: (4, 4) float64, rigid transform H → C, translation in [m].
    rms_px: reprojection RMS in [px] of the points the pose was fitted to (NaN if given).
    pose_covariance: (6, 6) covariance of the pose (rotation vector [rad], translation [m])
        of ``T_camera_plane``, or None when unknown.
    num_points: how many points the pose was fitted to (0 when given).
    """

    camera: CameraCalibration
    T_camera_plane: np.ndarray
    rms_px: float = float("nan")
    pose_covariance: np.ndarray | None = None
    num_points: int = 0

    def __post_init__(self) -> None:
        T = np.asarray(self.T_camera_plane, dtype=np.float64)
        check_rigid(T, "T_camera_plane")
        object.__setattr__(self, "T_camera_plane", T)
        if self.pose_covariance is not None:
            object.__setattr__(self, "pose_covariance",
                               finite_matrix("pose_covariance", self.pose_covariance, (6, 6)))
        if self.camera_center_h[2] == 0:
            raise InvalidInputError("the camera centre lies in the table plane")

    # --- construction ------------------------------------------------------------------

    @classmethod
    def from_pose(cls, camera: CameraCalibration, T_camera_plane: np.ndarray) -> WorkspacePlane:
        """A plane at a known pose (4, 4) H → C, translation in [m]."""
        return cls(camera=camera, T_camera_plane=np.asarray(T_camera_plane, dtype=np.float64))

    @classmethod
    def from_points(cls, camera: CameraCalibration, uv_px: np.ndarray, xy_m: np.ndarray, *,
                    pixel_sigma_px: float | None = None) -> WorkspacePlane:
        """Fit the plane pose to ≥ 4 image points whose table positions are known.

        uv_px: (N, 2) image positions in [px]. xy_m: (N, 2) positions on H in [m], not all
        on one line. pixel_sigma_px: the pixel noise in [px] used for ``pose_covariance``;
        None estimates it from the fit residuals (needs N ≥ 4; more points, better estimate).
        """
        uv = _as_points(uv_px, "uv_px")
        xy = _as_points(xy_m, "xy_m")
        if len(uv) != len(xy):
            raise InvalidInputError(f"uv_px has {len(uv)} points but xy_m has {len(xy)}")
        if len(uv) < _MIN_POINTS:
            raise CalibrationError(f"the plane needs at least {_MIN_POINTS} points, got {len(uv)}")
        centred = xy - xy.mean(axis=0)
        sv = np.linalg.svd(centred, compute_uv=False)
        if sv[1] < 1e-3 * max(sv[0], 1e-12):
            raise CalibrationError("the plane points are (nearly) collinear; spread them over "
                                   "the table")
        obj = np.column_stack([xy, np.zeros(len(xy))])
        return cls._fit(camera, obj, uv, pixel_sigma_px)

    @classmethod
    def from_board(cls, camera: CameraCalibration, image_bgr: np.ndarray, board: Board, *,
                   z_up: bool = False, pixel_sigma_px: float | None = None,
                   near: WorkspacePlane | None = None) -> WorkspacePlane:
        """The pose of a board lying at H's origin, from one image (PnP).

        H is the board frame (see :mod:`app.geometry.board`: z into the table); with
        ``z_up`` its y-axis is reversed instead, so that H is a right-handed table frame with
        z up (as the workspace master's and the demo rig's are). A plain chessboard can be
        read from either end (H turned 180° about the table's normal): its corners come in
        one fixed order (:func:`app.geometry.board.chessboard_order`), and with ``near``
        (the table plane in use, the camera unmoved) H takes the one of the two readings
        whose x-axis is nearer ``near``'s, so a new capture cannot turn W around.
        ChArUco boards are read one way only (``near`` is not used).
        """
        h, w = image_bgr.shape[:2]
        if (w, h) != camera.image_size:
            raise InvalidInputError(f"image is {w}×{h} px but the camera was calibrated at "
                                    f"{camera.image_size[0]}×{camera.image_size[1]} px")
        det = board.detect(image_bgr)
        if det is None:
            raise CalibrationError(f"no {board.kind} {board.spec} found in the image")
        obj = det.object_m * ([1.0, -1.0, 1.0] if z_up else 1.0)
        plane = cls._fit(camera, obj, det.image_px, pixel_sigma_px)
        if board.kind == "chessboard" and near is not None \
                and plane.T_camera_plane[:3, 0] @ near.T_camera_plane[:3, 0] < 0:
            # the other end's reading: corner i is the board's corner N - 1 - i
            plane = cls._fit(camera, obj, det.image_px[::-1], pixel_sigma_px)
        return plane

    @classmethod
    def from_master(cls, camera: CameraCalibration, image_bgr: np.ndarray,
                    master: WorkspaceMaster, *, min_markers: int = 2) -> WorkspacePlane:
        """The plane from one image of the printed workspace master (its marker corners).

        H is the master's frame (origin at marker 0's centre). Raises
        :class:`CalibrationError` when fewer than ``min_markers`` markers are found.
        """
        uv, xy, ids = master.correspondences(image_bgr)
        if len(ids) < min_markers:
            raise CalibrationError(f"found {len(ids)} of the master's {len(master.ids)} markers, "
                                   f"need {min_markers}; is the whole sheet in view and lit?")
        return cls.from_points(camera, uv, xy)

    @classmethod
    def _fit(cls, camera: CameraCalibration, obj: np.ndarray, uv: np.ndarray,
             sigma: float | None) -> WorkspacePlane:
        obj64 = np.ascontiguousarray(obj, dtype=np.float64).reshape(-1, 1, 3)
        uv64 = np.ascontiguousarray(uv, dtype=np.float64).reshape(-1, 1, 2)
        ok, rvec, tvec = cv2.solvePnP(obj64, uv64, camera.K, camera.dist,
                                      flags=cv2.SOLVEPNP_IPPE)
        if not ok:
            raise CalibrationError("the plane pose could not be solved (PnP failed)")
        rvec, tvec = cv2.solvePnPRefineLM(obj64, uv64, camera.K, camera.dist, rvec, tvec)
        proj, jac = cv2.projectPoints(obj64, rvec, tvec, camera.K, camera.dist)
        residuals = (proj.reshape(-1, 2) - uv.reshape(-1, 2)).ravel()
        n = len(obj64)
        rms = float(np.sqrt(np.mean(residuals.reshape(-1, 2) ** 2) * 2))
        if sigma is None:
            dof = 2 * n - 6
            sigma2 = float(residuals @ residuals / dof) if dof > 0 else float("nan")
        else:
            sigma2 = float(sigma) ** 2
        J = jac[:, :6]
        cov = None
        if np.isfinite(sigma2):
            try:
                cov = sigma2 * np.linalg.inv(J.T @ J)
            except np.linalg.LinAlgError:
                cov = None
        T = np.eye(4)
        T[:3, :3] = cv2.Rodrigues(rvec)[0]
        T[:3, 3] = tvec.ravel()
        if T[2, 3] <= 0:
            raise CalibrationError("the fitted plane lies behind the camera; check the points")
        return cls(camera=camera, T_camera_plane=T, rms_px=rms, pose_covariance=cov,
                   num_points=n)

    # --- mapping -----------------------------------------------------------------------

    @property
    def T_plane_camera(self) -> np.ndarray:
        """(4, 4) rigid transform C → H, translation in [m]."""
        return invert_rigid(self.T_camera_plane)

    @property
    def camera_center_h(self) -> np.ndarray:
        """(3,) the camera's optical centre in H in [m]."""
        return self.T_plane_camera[:3, 3]

    def pixel_to_plane(self, uv_px: np.ndarray) -> np.ndarray:
        """Pixels (N, 2) [px] → points on the table (N, 2) in H [m].

        Exact: undistortion, then the ray through the pixel meets z = 0. A pixel whose ray
        misses the table in front of the camera (above the horizon) gives NaN.
        """
        uv = _as_points(uv_px, "uv_px")
        return _intersect(self.camera.undistort_normalized(uv), self.T_plane_camera)

    def plane_to_pixel(self, xy_m: np.ndarray) -> np.ndarray:
        """Points on the table (N, 2) in H [m] → pixels (N, 2) [px], with distortion."""
        xy = _as_points(xy_m, "xy_m")
        pts = np.column_stack([xy, np.zeros(len(xy))])
        return self.camera.project(Transform(self.T_camera_plane).apply(pts))

    def point_covariance(self, uv_px: np.ndarray, pixel_sigma_px: float = 0.0) -> np.ndarray:
        """Predicted covariance (N, 2, 2) in [m²] of :meth:`pixel_to_plane` at these pixels.

        Propagates (first order) the pose uncertainty ``pose_covariance`` and an isotropic
        noise of ``pixel_sigma_px`` [px] on the query pixel itself. Intrinsics are taken as
        exact. Without a pose covariance only the pixel term remains.
        """
        uv = _as_points(uv_px, "uv_px")
        rvec = cv2.Rodrigues(self.T_camera_plane[:3, :3])[0].ravel()
        tvec = self.T_camera_plane[:3, 3]
        pose = np.concatenate([rvec, tvec])
        rays = self.camera.undistort_normalized(uv)

        def at_pose(p: np.ndarray) -> np.ndarray:
            T = np.eye(4)
            T[:3, :3] = cv2.Rodrigues(p[:3])[0]
            T[:3, 3] = p[3:]
            return _intersect(rays, invert_rigid(T))

        cov = np.zeros((len(uv), 2, 2))
        if self.pose_covariance is not None:
            steps = np.array([1e-6] * 3 + [1e-6 * max(1.0, float(np.linalg.norm(tvec)))] * 3)
            J = np.zeros((len(uv), 2, 6))
            for k in range(6):
                d = np.zeros(6)
                d[k] = steps[k]
                J[:, :, k] = (at_pose(pose + d) - at_pose(pose - d)) / (2 * steps[k])
            cov += J @ self.pose_covariance @ J.transpose(0, 2, 1)
        if pixel_sigma_px > 0:
            h = 1e-3
            Ju = (self.pixel_to_plane(uv + [h, 0]) - self.pixel_to_plane(uv - [h, 0])) / (2 * h)
            Jv = (self.pixel_to_plane(uv + [0, h]) - self.pixel_to_plane(uv - [0, h])) / (2 * h)
            Jp = np.stack([Ju, Jv], axis=2)
            cov += pixel_sigma_px ** 2 * Jp @ Jp.transpose(0, 2, 1)
        return cov


def _intersect(rays_xy: np.ndarray, T_plane_camera: np.ndarray) -> np.ndarray:
    """Normalised rays (N, 2) in C, pose C → H (4, 4) → hits of z = 0 in H (N, 2) [m]."""
    R, o = T_plane_camera[:3, :3], T_plane_camera[:3, 3]
    d = np.column_stack([rays_xy, np.ones(len(rays_xy))]) @ R.T
    with np.errstate(divide="ignore", invalid="ignore"):
        lam = -o[2] / d[:, 2]
    lam = np.where(lam > 0, lam, np.nan)
    return o[:2] + lam[:, None] * d[:, :2]


def _as_points(a: np.ndarray, name: str) -> np.ndarray:
    arr = np.asarray(a, dtype=np.float64)
    if arr.ndim == 1 and arr.shape == (2,):
        arr = arr[None, :]
    if arr.ndim != 2 or arr.shape[1] != 2:
        raise InvalidInputError(f"{name} must have shape (N, 2), got {arr.shape}")
    return arr


def check_rigid(T: np.ndarray, name: str) -> None:
    """Raise :class:`InvalidInputError` unless T is a finite (4, 4) rigid transform."""
    if T.shape != (4, 4) or not np.all(np.isfinite(T)):
        raise InvalidInputError(f"{name} must be a finite (4, 4) matrix, got shape {T.shape}")
    R = T[:3, :3]
    if not np.allclose(T[3], [0, 0, 0, 1]) or not np.allclose(R @ R.T, np.eye(3), atol=1e-6) \
            or abs(np.linalg.det(R) - 1.0) > 1e-6:
        raise InvalidInputError(f"{name} must be rigid: orthonormal rotation with det = +1 and "
                                "last row [0, 0, 0, 1]")


def invert_rigid(T: np.ndarray) -> np.ndarray:
    """Inverse of a (4, 4) rigid transform."""
    out = np.eye(4)
    out[:3, :3] = T[:3, :3].T
    out[:3, 3] = -T[:3, :3].T @ T[:3, 3]
    return out


def look_at(eye_m: np.ndarray, target_m: np.ndarray,
            up: np.ndarray | tuple[float, float, float] = (0.0, 1.0, 0.0)) -> np.ndarray:
    """T_camera_plane (4, 4) of a camera at ``eye_m`` (3,) [m] in H looking at ``target_m``.

    up: (3,) direction in H that should point towards the top of the image (v = 0).
    Example: a camera at (0.2, 0.3, -1.0) looking at (0.2, 0.3, 0.0) with up = (0, -1, 0)
    sees H's +x to the right and +y downwards in the image, as it sees a board lying face
    up (H's z points into the table, so the camera is at negative z).
    """
    eye = np.asarray(eye_m, dtype=np.float64)
    z = np.asarray(target_m, dtype=np.float64) - eye
    if np.linalg.norm(z) == 0:
        raise InvalidInputError("eye and target coincide")
    z /= np.linalg.norm(z)
    up = np.asarray(up, dtype=np.float64)
    y = -(up - (up @ z) * z)
    if np.linalg.norm(y) < 1e-9:
        raise InvalidInputError("up is parallel to the viewing direction")
    y /= np.linalg.norm(y)
    x = np.cross(y, z)
    T_plane_camera = np.eye(4)
    T_plane_camera[:3, :3] = np.column_stack([x, y, z])
    T_plane_camera[:3, 3] = eye
    return invert_rigid(T_plane_camera)
