"""One calibration, headless: capture views, refuse bad ones, fit, assemble the profile.

The rules a calibration must follow live here, so the wizard (``app/ui/wizard/``) and
``handsfree calibrate …`` (``app/geometry/cli.py``) apply the same ones with the same
words:

- a view of another size than the views so far, one without the board, or one almost
  the same as an earlier view (every shared corner within :data:`SIMILAR_VIEW_FRACTION`
  of the image diagonal and :data:`SIMILAR_VIEW_BOARD_FRACTION` of the board's diagonal
  in the image) is refused;
- a table plane tilted more than :data:`MAX_TILT_DEG` from the last one is refused
  (a board held up in the air is not the table) unless the camera moved;
- a new table plane puts H's origin wherever the board lay, so the H → W offset is
  centred (:func:`centred_offset`) to keep the hand inside W;
- the profile is assembled from this session's parts, else the active profile's, and
  a table plane fitted with other intrinsics than the camera's is refused.

Nothing here is written to disk or used by the pipeline until :meth:`save`.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from app.errors import CalibrationError
from app.geometry.board import Board, BoardDetection
from app.geometry.camera import (
    CameraCalibration,
    CameraCalibrationConfig,
    Coverage,
    calibrate_camera,
)
from app.geometry.plane import WorkspacePlane
from app.geometry.profile import CalibrationProfile
from app.geometry.robot_fit import RobotFit
from app.geometry.workspace_map import WorkspaceMap

SIMILAR_VIEW_FRACTION = 0.02
"""A view whose corners all moved less than this fraction of the image diagonal from an
earlier view's is refused as a duplicate."""

SIMILAR_VIEW_BOARD_FRACTION = 0.05
"""... and less than this fraction of the board's own diagonal in the image: a board seen
small (far away) moves few pixels when tilted, and such a view still adds a pose."""

SIMILAR_VIEW_SHARED = 0.8
"""Two views are compared only when they share at least this fraction of their corners."""

DEFAULT_BOARD = Board.chessboard(9, 6, 0.025)
"""The board a session starts with: OpenCV's 9 × 6 inner-corner chessboard, 25 mm squares."""

MAX_TILT_DEG = 15.0
"""A new table plane tilted more than this from the last one [deg] is refused, unless the
camera moved."""


class TiltedPlaneError(CalibrationError):
    """A table plane tilted too far from the last one; ``tilt_deg`` says how far [deg]."""

    def __init__(self, tilt_deg: float) -> None:
        self.tilt_deg = tilt_deg
        super().__init__(f"this board is tilted {tilt_deg:.0f}° from the table found before "
                         f"(at most {MAX_TILT_DEG:.0f}°): it is not lying on the table. Lay it "
                         "flat and fit the plane again")


@dataclass(frozen=True)
class CapturedView:
    """One accepted calibration image.

    name: how the user knows it ("view N" in the wizard, the file name on the command line).
    image_bgr: (H, W, 3) uint8, a copy owned by the view.
    detection: the corners found in it when it was captured.
    """

    name: str
    image_bgr: np.ndarray
    detection: BoardDetection


def tilt_deg(plane: WorkspacePlane, reference: WorkspacePlane) -> float:
    """Angle [deg] between the normals of two table planes, both seen from the camera."""
    n_new = np.asarray(plane.T_camera_plane, float)[:3, 2]
    n_ref = np.asarray(reference.T_camera_plane, float)[:3, 2]
    return float(np.degrees(np.arccos(np.clip(abs(n_new @ n_ref), 0.0, 1.0))))


RANGE_PERCENTILES = (5.0, 95.0)
"""The part of a set of table points whose middle :func:`centred_offset` centres [%]: a
few stray positions (a hand coming into view, a tracking glitch) do not move it."""


def centred_offset(profile: CalibrationProfile, uv_px: np.ndarray,
                   centre_w: np.ndarray) -> tuple[float, float]:
    """The H → W offset [m] that puts the middle of the table points under the pixels
    ``uv_px`` (2,) or (N, 2) [px] at ``centre_w`` (2,) [m] on W, keeping the profile's K_s
    and rotation (pixels that see no table point are left out). The middle of several
    points is that of their range on W (between the :data:`RANGE_PERCENTILES`, per axis),
    not their mean or median: as many of them as can fit then lie inside W, wherever they
    dwell most.

    A table plane from a board puts H's origin at the board's corner, wherever the board
    lay; with the previous offset the hand can then map far outside W. Centring what the
    camera sees (or where the fingertip went) on W's centre gives a chain that drives
    inside W.
    """
    uv = np.asarray(uv_px, float).reshape(-1, 2)
    xy_h = profile.plane.pixel_to_plane(uv)[:, :2]
    xy_h = xy_h[np.all(np.isfinite(xy_h), axis=1)]  # pixels above the horizon: no point
    if len(xy_h) == 0:
        raise CalibrationError("that pixel does not look at the table; point the camera at it")
    unshifted = profile.workspace.replace(offset_m=(0.0, 0.0), affine=None)
    xy_w = unshifted.plane_to_workspace(xy_h)
    low, high = np.percentile(xy_w, RANGE_PERCENTILES, axis=0)
    middle = (low + high) / 2
    return (float(centre_w[0] - middle[0]), float(centre_w[1] - middle[1]))


def same_intrinsics(a: CameraCalibration, b: CameraCalibration) -> bool:
    """Whether two calibrations describe the same camera (K, distortion, image size)."""
    return bool(np.allclose(a.K, b.K) and np.allclose(a.dist, b.dist)
                and a.image_size == b.image_size)


@dataclass
class CalibrationSession:
    """What one calibration has found so far (in memory only).

    board: the board the views show (also the one laid on the table for the plane);
        changing it does not clear the views (:meth:`clear_views` does).
    camera: intrinsics computed (or loaded) in this session, or None.
    plane: the table plane H accepted in this session, or None.
    robot_fit: the W → R fit of this session, or None.
    mapping: the H → W map set in this session, or None.
    views: the accepted views, in capture order.
    """

    board: Board = DEFAULT_BOARD
    camera: CameraCalibration | None = None
    plane: WorkspacePlane | None = None
    robot_fit: RobotFit | None = None
    mapping: WorkspaceMap | None = None
    views: list[CapturedView] = field(default_factory=list)

    # --- camera views ------------------------------------------------------------------

    @property
    def image_size(self) -> tuple[int, int] | None:
        """(width, height) [px] of the views so far, None before the first."""
        if not self.views:
            return None
        shape = self.views[0].image_bgr.shape
        return (int(shape[1]), int(shape[0]))

    def add_view(self, name: str, image_bgr: np.ndarray) -> CapturedView:
        """Accept ``image_bgr`` (H, W, 3) uint8 as view ``name``, or raise
        :class:`CalibrationError` saying why not (size, no board, a duplicate); the message
        calls the image "this frame" / "this view" (front ends name it where they need to)."""
        image = np.asarray(image_bgr)
        size = (int(image.shape[1]), int(image.shape[0]))
        known = self.image_size
        if known is not None and size != known:
            raise CalibrationError(f"this frame is {size[0]}×{size[1]} px but the views so far are "
                                   f"{known[0]}×{known[1]} px. Clear the views to start again "
                                   "at the new size")
        if any(v.name == name for v in self.views):
            raise CalibrationError(f"there is already a view named {name!r}")
        detection = self.board.detect(image)
        if detection is None:
            raise CalibrationError(f"no {self.board.spec} board found in this frame. Hold the whole "
                                   "board inside the image, flat and well lit, and check that "
                                   "the board settings match the printed board")
        similar = self.similar_view(detection, size)
        if similar is not None:
            raise CalibrationError(f"this view is almost the same as {similar}. Move or tilt the "
                                   "board between views")
        view = CapturedView(name, image.copy(), detection)
        self.views.append(view)
        return view

    def similar_view(self, detection: BoardDetection, size: tuple[int, int]) -> str | None:
        """Name of an accepted view whose shared corners all lie within
        :data:`SIMILAR_VIEW_FRACTION` of the image diagonal and
        :data:`SIMILAR_VIEW_BOARD_FRACTION` of the board's diagonal in the image of
        ``detection``'s, else None."""
        board_px = float(np.hypot(*np.ptp(detection.image_px, axis=0)))
        limit = min(SIMILAR_VIEW_FRACTION * float(np.hypot(*size)),
                    SIMILAR_VIEW_BOARD_FRACTION * board_px)
        for view in self.views:
            old = view.detection
            common, i_new, i_old = np.intersect1d(detection.ids, old.ids, return_indices=True)
            if len(common) < SIMILAR_VIEW_SHARED * max(len(detection.ids), len(old.ids)):
                continue
            shift = np.linalg.norm(detection.image_px[i_new] - old.image_px[i_old], axis=1)
            if shift.max() < limit:
                return view.name
        return None

    def drop_view(self, name: str) -> None:
        """Forget view ``name``; raises :class:`CalibrationError` listing the views when
        there is none of that name."""
        kept = [v for v in self.views if v.name != name]
        if len(kept) == len(self.views):
            names = ", ".join(v.name for v in self.views) or "none"
            raise CalibrationError(f"there is no {name}; captured views: {names}")
        self.views = kept

    def clear_views(self) -> None:
        """Forget every view (a computed camera stays until recomputed)."""
        self.views = []

    def coverage(self, grid: tuple[int, int]) -> Coverage | None:
        """Image cells (cols, rows) holding corners of the views, None before the first."""
        size = self.image_size
        if size is None:
            return None
        return Coverage.of([v.detection.image_px for v in self.views], size, grid)

    def calibrate(self, config: CameraCalibrationConfig | None = None) -> CameraCalibration:
        """Intrinsics from the accepted views (:func:`calibrate_camera`); they become
        ``camera``. Raises :class:`CalibrationError` with too few views."""
        config = config or CameraCalibrationConfig()
        if len(self.views) < config.min_views:
            raise CalibrationError(f"{len(self.views)} views captured, at least "
                                   f"{config.min_views} are needed, at different places "
                                   "and tilts")
        camera = calibrate_camera([(v.name, v.image_bgr) for v in self.views], self.board,
                                  config=config)
        self.camera = camera
        return camera

    # --- table plane -------------------------------------------------------------------

    def accept_plane(self, plane: WorkspacePlane, *, reference: WorkspacePlane | None,
                     camera_moved: bool = False) -> WorkspacePlane:
        """Take ``plane`` as the table H, or raise :class:`TiltedPlaneError` when it is
        tilted more than :data:`MAX_TILT_DEG` from ``reference`` (the last table plane;
        None: no check) and the camera did not move."""
        if reference is not None and not camera_moved:
            tilt = tilt_deg(plane, reference)
            if tilt > MAX_TILT_DEG:
                raise TiltedPlaneError(tilt)
        self.plane = plane
        return plane

    # --- the profile -------------------------------------------------------------------

    def assemble(self, active: CalibrationProfile | None, name: str) -> CalibrationProfile:
        """The profile this session would save: its parts, else ``active``'s.

        Raises :class:`CalibrationError` saying what to do when a part is missing or when
        the table plane belongs to other intrinsics than the camera.
        """
        camera = self.camera or (active.camera if active is not None else None)
        if camera is None:
            raise CalibrationError("there is no camera calibration; do step 1 (Camera) "
                                   "(on the command line: handsfree calibrate camera)")
        plane = self.plane or (active.plane if active is not None else None)
        if plane is None:
            raise CalibrationError("there is no table plane; do step 2 (Plane H) "
                                   "(on the command line: handsfree calibrate plane)")
        if not same_intrinsics(plane.camera, camera):
            raise CalibrationError("the camera was recalibrated after the table plane was "
                                   "found; do step 2 (Plane H) again with the new camera "
                                   "(on the command line: handsfree calibrate plane)")
        robot = self.robot_fit or (active.robot if active is not None else None)
        if robot is None:
            raise CalibrationError("there is no W → R fit; do step 3 (Robot) "
                                   "(on the command line: handsfree calibrate robot)")
        workspace = self.mapping or (active.workspace if active is not None
                                     else WorkspaceMap())
        return CalibrationProfile(camera=camera, plane=plane, workspace=workspace,
                                  robot=robot, name=name)

    def centre(self, active: CalibrationProfile | None, centre_w: np.ndarray,
               uv_px: np.ndarray | None = None) -> tuple[float, float]:
        """Set ``mapping``'s offset so the table point under ``uv_px`` (2,) [px] (default:
        the middle of the image) maps to ``centre_w`` (2,) [m] on W; returns the offset [m]."""
        profile = self.assemble(active, "preview")
        uv = (np.asarray(profile.camera.image_size, float) / 2 if uv_px is None
              else np.asarray(uv_px, float))
        offset = centred_offset(profile, uv, np.asarray(centre_w, float).reshape(2))
        self.mapping = profile.workspace.replace(offset_m=offset, affine=None)
        return offset

    def save(self, path: Path, active: CalibrationProfile | None,
             name: str) -> CalibrationProfile:
        """Assemble the profile and write it to ``path`` (atomically, the previous file kept
        as ``.bak``: :meth:`CalibrationProfile.save`); returns it."""
        profile = self.assemble(active, name)
        profile.save(path)
        return profile
