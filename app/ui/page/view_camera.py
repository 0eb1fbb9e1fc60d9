"""Where the 3-D view's camera starts: W, the table and the objects framed in the part of
the view that the panels leave visible.

viser draws the 3-D canvas under its control panel: on a desktop page the panel floats
over the canvas' right side (at 1280 × 720, beside the docked camera panel, only the left
~56 % of the canvas is clear), on a phone the bottom sheet covers the lower ~60 %. A camera
that centres W on the canvas puts it behind the panel. So every camera here aims at a
*region* of the canvas (:data:`DESKTOP_REGION`, :data:`PHONE_REGION`, in normalized device
coordinates: x right, y up, both in [-1, 1]) instead of its centre.

The framing is computed from points in R (W's corners lifted off the plane by the objects'
height: :func:`workspace_points_R`), so it follows the calibration: ``server.initial_camera``
(what a new page starts with and *Reset View* returns to) is framed for a desktop page, and
each page is framed once more for its own canvas (:class:`ViewFraming`) when its browser
first reports the canvas size (the aspect says desktop or phone:
:mod:`app.ui.page.viewer_layout`). A page's camera is set once; after that it is the user's.

To point a viewer's camera at something else (e.g. a gizmo): :func:`look_at_point`.
"""

from __future__ import annotations

import threading
from dataclasses import dataclass

import numpy as np
import viser

from app.ui.page.viewer_layout import Layout, layout_of


@dataclass(frozen=True)
class Region:
    """A rectangle of the canvas in normalized device coordinates (x right, y up, [-1, 1])."""

    x0: float
    x1: float
    y0: float
    y1: float


DESKTOP_REGION = Region(-0.92, -0.02, -0.82, 0.82)
"""The canvas' left half: the floating control panel covers the right (at 1280 × 720 from
x ≈ +0.11 on; wider windows leave more)."""
PHONE_REGION = Region(-0.9, 0.9, 0.26, 0.9)
"""The canvas' top: the bottom sheet covers a 390 × 844 phone's page from y ≈ +0.2 down."""
UNSURE_REGION = Region(-0.9, -0.02, 0.26, 0.9)
"""Both at once (the top left), for a canvas that could be either."""
INITIAL_ASPECT = 1.05
"""Canvas width / height assumed before a page reports (a desktop page beside the docked
camera panel: 756 × 720 at 1280 × 720)."""
DEFAULT_FOV_RAD = 75.0 * np.pi / 180.0
"""viser's vertical field of view [rad] (three.js' default), until a page reports its own."""
OBJECT_HEIGHT_M = 0.12
"""How far the framed box reaches off W along its normal [m]: the objects and the bin."""
TABLE_DEPTH_M = 0.03
"""How far it reaches behind W [m]: the table's thickness."""
_UP_R = np.array([0.0, 0.0, 1.0])


def region_for(layout: Layout) -> Region:
    """The clear part of the canvas of a page judged ``layout``."""
    return {Layout.DESKTOP: DESKTOP_REGION, Layout.PHONE: PHONE_REGION}.get(layout, UNSURE_REGION)


@dataclass(frozen=True)
class CameraPose:
    """A viser camera: position and look_at in R [m] (scene up stays +z of R)."""

    position_R: np.ndarray
    look_at_R: np.ndarray


def _unit_normal_R(c: np.ndarray) -> np.ndarray | None:
    """W's unit normal in R from its corners (4, 3) [m], or None when they are not finite
    or span no plane (sides under 0.1 mm)."""
    n = np.cross(c[1] - c[0], c[3] - c[0])
    length = float(np.linalg.norm(n))
    return n / length if np.isfinite(c).all() and length > 1e-8 else None


def spans_a_plane(corners_R: np.ndarray) -> bool:
    """Whether W's corners (4, 3) in R [m] are finite and span a plane, so that there is
    a W to frame."""
    return _unit_normal_R(np.asarray(corners_R, dtype=float).reshape(4, 3)) is not None


def _normal_R(c: np.ndarray) -> np.ndarray:
    """W's unit normal in R from its corners (4, 3) [m]; ValueError when they span no
    plane (see :func:`spans_a_plane`)."""
    n = _unit_normal_R(c)
    if n is None:
        raise ValueError(f"W's corners span no plane to frame: {c.tolist()}")
    return n


def workspace_points_R(corners_R: np.ndarray) -> np.ndarray:
    """(12, 3) [m] the box to frame: W's corners (4, 3) in R, ordered (0, 0), (w, 0),
    (w, h), (0, h), and the same lifted ``OBJECT_HEIGHT_M`` along W's normal and sunk
    ``TABLE_DEPTH_M`` behind it."""
    c = np.asarray(corners_R, dtype=float).reshape(4, 3)
    n = _normal_R(c)
    return np.concatenate([c, c + OBJECT_HEIGHT_M * n, c - TABLE_DEPTH_M * n])


def view_direction_R(corners_R: np.ndarray) -> np.ndarray:
    """(3,) unit vector from W's centre towards the eye: in front of W (the side its normal
    points to, where the objects are), raised and turned aside so the arm does not hide W."""
    c = np.asarray(corners_R, dtype=float).reshape(4, 3)
    n = _normal_R(c)
    out = c.mean(axis=0) * np.array([1.0, 1.0, 0.0])           # robot base → W, horizontal
    out = out / np.linalg.norm(out) if np.linalg.norm(out) > 1e-6 else np.array([1.0, 0, 0])
    side = -np.cross(_UP_R, out)                                 # the robot's right
    d = n + 0.9 * side + 0.5 * _UP_R
    return d / np.linalg.norm(d)


def frame_points(points_R: np.ndarray, direction_R: np.ndarray, aspect: float,
                 region: Region, fov_rad: float = DEFAULT_FOV_RAD) -> CameraPose:
    """The closest camera looking along ``-direction_R`` (scene up +z) that shows every
    point of ``points_R`` (n, 3) [m] inside ``region`` of a canvas of ``aspect`` (width /
    height) and vertical field of view ``fov_rad``; it looks at the points' centre.

    With the orientation fixed, each bound is linear in the eye's position: for a depth the
    eye's sideways and upward offsets each have an interval (empty when too close), so the
    depth is found by bisection and the offsets put the points in the region's middle.
    """
    p = np.asarray(points_R, dtype=float).reshape(-1, 3)
    f = -np.asarray(direction_R, dtype=float)
    f /= np.linalg.norm(f)
    up = _UP_R if abs(f @ _UP_R) < 0.999 else np.array([0.0, 1.0, 0.0])
    r = np.cross(f, up)
    r /= np.linalg.norm(r)
    u = np.cross(r, f)
    ty = np.tan(fov_rad / 2)
    tx = aspect * ty
    pr, pu, pf = p @ r, p @ u, p @ f

    def interval(pc: np.ndarray, lo: float, hi: float, t: float, e_f: float):
        depth = pf - e_f
        return np.max(pc - hi * t * depth), np.min(pc - lo * t * depth)

    def fits(e_f: float) -> bool:
        if np.min(pf - e_f) < 0.05:
            return False
        a, b = interval(pr, region.x0, region.x1, tx, e_f)
        c, d = interval(pu, region.y0, region.y1, ty, e_f)
        return a <= b and c <= d

    span = float(np.max(np.ptp(p, axis=0))) + 0.1
    near, far = float(np.min(pf)) - 0.05, float(np.min(pf)) - 100.0 * span
    for _ in range(60):                          # near: too close (or unknown); far: fits
        mid = (near + far) / 2
        near, far = (near, mid) if fits(mid) else (mid, far)
    e_f = far
    e_r = float(np.mean(interval(pr, region.x0, region.x1, tx, e_f)))
    e_u = float(np.mean(interval(pu, region.y0, region.y1, ty, e_f)))
    eye = e_r * r + e_u * u + e_f * f
    centre = p.mean(axis=0)
    return CameraPose(eye, eye + f * float(f @ (centre - eye)))


def look_at_point(camera: viser.CameraHandle, p_R: np.ndarray, radius_m: float = 0.15,
                  direction_R: np.ndarray | None = None) -> CameraPose:
    """Point one viewer's ``camera`` (``client.camera``, after its first report) at
    ``p_R`` (3,) [m]: a ball of ``radius_m`` [m] around it fills the clear part of that
    page's canvas, seen along ``-direction_R`` (default: the camera's current direction, so
    the user's angle is kept). Returns the pose set."""
    if direction_R is None:
        direction_R = np.asarray(camera.position) - np.asarray(camera.look_at)
    box = np.asarray(p_R, float) + radius_m * np.array(
        [[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)], float)
    pose = _frame_for(camera, box, np.asarray(direction_R, float))
    _apply(camera, pose)
    return pose


def _frame_for(camera: viser.CameraHandle, points_R: np.ndarray,
               direction_R: np.ndarray) -> CameraPose:
    w, h = camera.image_width, camera.image_height
    aspect = w / h if w > 0 and h > 0 else INITIAL_ASPECT
    fov = camera.fov if camera.fov > 0 else DEFAULT_FOV_RAD
    return frame_points(points_R, direction_R, aspect, region_for(layout_of(w, h)), fov)


def _apply(camera: viser.CameraHandle, pose: CameraPose) -> None:
    camera.position = pose.position_R       # moves look_at along: set it after
    camera.look_at = pose.look_at_R


class ViewFraming:
    """Frames W for ``server.initial_camera``, and for each page's own canvas until its
    user moves the camera.

    A page's canvas changes size while the page builds (the docked camera panel comes in
    after the first report) and when the window is resized or a phone turned: each new
    size re-frames the page as long as its camera is still where the framing put it.

    server: the viser server.
    """

    def __init__(self, server: viser.ViserServer) -> None:
        self._server = server
        self._lock = threading.Lock()
        self._corners_R: np.ndarray | None = None
        self._placed: dict[int, _Placed] = {}
        self._users: set[int] = set()
        server.on_client_connect(self._connect)
        server.on_client_disconnect(self._disconnect)

    def frame(self, corners_R: np.ndarray) -> CameraPose | None:
        """W's corners (4, 3) in R [m] moved (start, or a new calibration): the initial
        camera (new pages, *Reset View*) frames them, and so does every open page whose
        camera its user has not moved. Corners that span no plane (no W to frame) leave
        every camera where it is (None)."""
        corners = np.asarray(corners_R, dtype=float).reshape(4, 3).copy()
        if not spans_a_plane(corners):
            return None
        points, direction = workspace_points_R(corners), view_direction_R(corners)
        pose = frame_points(points, direction, INITIAL_ASPECT, DESKTOP_REGION)
        cam = self._server.initial_camera
        cam.position = tuple(pose.position_R)
        cam.look_at = tuple(pose.look_at_R)
        clients = self._server.get_clients()
        moves = []
        with self._lock:
            self._corners_R = corners
            for cid, placed in self._placed.items():
                client = clients.get(cid)
                if client is not None and cid not in self._users:
                    placed.pose = _frame_for(client.camera, points, direction)
                    placed.landed = False
                    moves.append((client.camera, placed.pose))
        for camera, page_pose in moves:
            _apply(camera, page_pose)
        return pose

    def _connect(self, client: viser.ClientHandle) -> None:
        client.camera.on_update(self._reported)

    def _disconnect(self, client: viser.ClientHandle) -> None:
        with self._lock:
            self._placed.pop(client.client_id, None)
            self._users.discard(client.client_id)

    def _reported(self, camera: viser.CameraHandle) -> None:
        """A page's camera message: frame it for its canvas' size, unless it has that
        framing already or its user has moved the camera. Reports that cross a framing on
        the wire still show older poses: a move counts as the user's only once the page
        has reported the framing itself."""
        cid, size = camera.client.client_id, (camera.image_width, camera.image_height)
        with self._lock:
            corners, placed = self._corners_R, self._placed.get(cid)
            if corners is None or cid in self._users or min(size) <= 0:
                return
            if placed is not None:
                here = _at(camera, placed.pose)
                if placed.landed and not here:
                    self._users.add(cid)            # moved by its user: the camera is theirs
                    return
                placed.landed |= here
                if placed.size == size:
                    return
            pose = _frame_for(camera, workspace_points_R(corners), view_direction_R(corners))
            self._placed[cid] = _Placed(pose, size)
        _apply(camera, pose)


@dataclass
class _Placed:
    """The framing sent to one page: for its canvas ``size`` [device px]; ``landed`` once
    the page reported being there."""

    pose: CameraPose
    size: tuple[int, int]
    landed: bool = False


def _at(camera: viser.CameraHandle, pose: CameraPose, tol_m: float = 2e-3) -> bool:
    """Whether ``camera`` is at ``pose`` (within ``tol_m`` [m]; the browser reports floats)."""
    return bool(np.allclose(camera.position, pose.position_R, atol=tol_m)
                and np.allclose(camera.look_at, pose.look_at_R, atol=tol_m))
