"""HandMapper: the whole chain, and the H → W map edited while it runs."""

from __future__ import annotations

import numpy as np

from app.geometry import CalibrationProfile, WorkspaceMap, look_at
from app.geometry.mapper import HandMapper

from .conftest import SIM_DIST, SIM_K, SIM_SIZE


def _profile() -> CalibrationProfile:
    T_rw = np.eye(4)
    T_rw[:3, :3] = [[0, 1, 0], [-1, 0, 0], [0, 0, 1]]
    T_rw[:3, 3] = [0.55, 0.2, 0.08]
    return CalibrationProfile.synthetic(
        K=SIM_K, dist=SIM_DIST, image_size=SIM_SIZE,
        T_camera_plane=look_at([0.2, 0.3, -0.9], [0.22, 0.32, 0.0], up=(0.0, -1.0, 0.0)),
        T_robot_workspace=T_rw, workspace=WorkspaceMap(scale=0.5, offset_m=(0.02, 0.0)))


def test_pixel_to_robot_is_the_composition_of_its_steps():
    mapper = HandMapper(_profile())
    uv = np.array([[300.0, 200.0], [960.0, 540.0], [1700.0, 900.0]])
    xy_h = mapper.pixel_to_plane(uv)
    xy_w = mapper.pixel_to_workspace(uv)
    np.testing.assert_allclose(xy_w, 0.5 * xy_h + [0.02, 0.0], atol=1e-12)
    p_r = mapper.pixel_to_robot(uv)
    assert p_r.shape == (3, 3)
    np.testing.assert_allclose(p_r, mapper.workspace_to_robot(xy_w), atol=1e-12)
    np.testing.assert_allclose(p_r[:, 2], 0.08)
    np.testing.assert_allclose(mapper.robot_to_workspace(p_r), xy_w, atol=1e-12)
    np.testing.assert_allclose(mapper.workspace_to_pixel(xy_w), uv, atol=1e-6)


def test_editing_the_workspace_map_moves_the_target_and_notifies():
    mapper = HandMapper(_profile())
    seen = []
    mapper.on_update(lambda m: seen.append(m.workspace_map.scale))
    uv = np.array([[960.0, 540.0]])
    before = mapper.pixel_to_workspace(uv)
    mapper.update_workspace_map(scale=1.0)
    after = mapper.pixel_to_workspace(uv)
    np.testing.assert_allclose(after - [0.02, 0.0], 2 * (before - [0.02, 0.0]), atol=1e-12)
    mapper.workspace_map = WorkspaceMap(rotation_rad=np.pi)
    np.testing.assert_allclose(mapper.pixel_to_workspace(uv), -mapper.pixel_to_plane(uv),
                               atol=1e-12)
    assert seen == [1.0, 1.0]


def test_predicted_std_grows_with_pixel_noise_and_scale():
    mapper = HandMapper(_profile())
    uv = np.array([[960.0, 540.0]])
    one = mapper.workspace_std_m(uv, pixel_sigma_px=1.0)[0]
    # near the optical axis, 1 px is distance / f on H per axis; K_s = 0.5 halves it on W
    plane = mapper.profile.plane
    hit = np.append(plane.pixel_to_plane(uv)[0], 0.0)
    distance = np.linalg.norm(plane.camera_center_h - hit)
    expected = 0.5 * np.sqrt(2) * distance / 1051.0
    assert abs(one - expected) / expected < 0.1
    assert mapper.workspace_std_m(uv, pixel_sigma_px=2.0)[0] > 1.9 * one
