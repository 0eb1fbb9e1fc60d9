"""The 3-D view's framing (``app.ui.page.view_camera``), as numbers: every framed point
projects inside the aimed region, the framing is as close as that allows, and it follows W."""

from __future__ import annotations

import numpy as np
import pytest

from app.robot import RobotConfig, Workspace
from app.ui.page.view_camera import (
    DESKTOP_REGION,
    PHONE_REGION,
    frame_points,
    view_direction_R,
    workspace_points_R,
)


def corners_of(ws: Workspace) -> np.ndarray:
    w, h = ws.size_m
    return np.array([ws.to_robot(np.array(p, float)) for p in
                     ((0, 0, 0), (w, 0, 0), (w, h, 0), (0, h, 0))])


def ndc(pose, points_R, aspect, fov):
    """Normalized device coordinates (x right, y up) of ``points_R`` through ``pose``."""
    f = pose.look_at_R - pose.position_R
    f /= np.linalg.norm(f)
    r = np.cross(f, (0, 0, 1.0))
    r /= np.linalg.norm(r)
    u = np.cross(r, f)
    p = points_R - pose.position_R
    ty = np.tan(fov / 2)
    return np.stack([(p @ r) / (p @ f) / (aspect * ty), (p @ u) / (p @ f) / ty], axis=1)


@pytest.mark.parametrize("aspect, region", [(1.05, DESKTOP_REGION), (1.6, DESKTOP_REGION),
                                            (0.46, PHONE_REGION)])
@pytest.mark.parametrize("shift", [(0, 0, 0), (0.1, -0.2, 0.3)])
def test_w_lands_in_the_region_and_fills_it(aspect, region, shift):
    ws = Workspace(RobotConfig.named("sawyer").workspace)
    corners = corners_of(ws) + np.array(shift, float)
    points = workspace_points_R(corners)
    fov = np.deg2rad(75.0)
    pose = frame_points(points, view_direction_R(corners), aspect, region, fov)
    xy = ndc(pose, points, aspect, fov)
    eps = 1e-6
    assert np.all(xy[:, 0] >= region.x0 - eps) and np.all(xy[:, 0] <= region.x1 + eps)
    assert np.all(xy[:, 1] >= region.y0 - eps) and np.all(xy[:, 1] <= region.y1 + eps)
    # as close as the region allows: the points touch its bounds on one axis
    touches_x = np.isclose(xy[:, 0].min(), region.x0, atol=1e-3) and \
        np.isclose(xy[:, 0].max(), region.x1, atol=1e-3)
    touches_y = np.isclose(xy[:, 1].min(), region.y0, atol=1e-3) and \
        np.isclose(xy[:, 1].max(), region.y1, atol=1e-3)
    assert touches_x or touches_y
    # the eye is in front of W (its normal's side) and looks down at it
    normal = np.cross(corners[1] - corners[0], corners[3] - corners[0])
    assert (pose.position_R - corners.mean(axis=0)) @ normal > 0
    assert (pose.look_at_R - pose.position_R)[2] < 0


def test_a_horizontal_w_is_seen_from_above():
    T = np.eye(4)
    T[:3, 3] = (0.5, -0.2, 0.0)
    corners = np.array([T[:3, :3] @ p + T[:3, 3] for p in
                        np.array([(0, 0, 0), (0.4, 0, 0), (0.4, 0.3, 0), (0, 0.3, 0)], float)])
    d = view_direction_R(corners)
    assert d[2] > 0.5                                   # mostly from above


@pytest.mark.parametrize("corners", [np.zeros((4, 3)), np.full((4, 3), np.nan),
                                     np.array([[0, 0, 0], [0.3, 0, 0], [0.6, 0, 0], [0, 0, 0]])])
def test_corners_that_span_no_plane_leave_the_camera_where_it_is(corners):
    """No W to frame (all corners at one point, not numbers, on one line): the initial
    camera keeps its pose (no NaN sent to the pages), and the framing functions say why."""
    import viser
    from conftest import free_port

    from app.ui.page.view_camera import ViewFraming, spans_a_plane

    assert not spans_a_plane(corners)
    with pytest.raises(ValueError, match="span no plane"):
        view_direction_R(corners)
    server = viser.ViserServer(host="127.0.0.1", port=free_port(), verbose=False)
    try:
        framing = ViewFraming(server)
        good = corners_of(Workspace(RobotConfig.named("sawyer").workspace))
        placed = framing.frame(good)
        assert placed is not None
        with np.errstate(all="raise"):
            assert framing.frame(corners) is None
        assert np.allclose(server.initial_camera.position, placed.position_R)
        assert np.allclose(server.initial_camera.look_at, placed.look_at_R)
    finally:
        server.stop()
