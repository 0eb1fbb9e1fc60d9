"""Profile files: round trip, atomic save with a backup, and validation that names fields."""

from __future__ import annotations

import numpy as np
import pytest
import yaml

from app.errors import InvalidInputError, ProfileError
from app.geometry import (
    CalibrationProfile,
    HandMapper,
    WorkspaceMap,
    WorkspacePlane,
    fit_robot_workspace,
    look_at,
)

from .conftest import SIM_SIZE, sim_camera, sim_pose


def _profile() -> CalibrationProfile:
    cam = sim_camera()
    truth = WorkspacePlane.from_pose(cam, sim_pose())
    xy = np.array([[0, 0], [0.45, 0], [0.45, 0.7], [0, 0.7], [0.2, 0.3]])
    noisy = truth.plane_to_pixel(xy) + np.random.default_rng(0).normal(0, 0.3, (5, 2))
    plane = WorkspacePlane.from_points(cam, noisy, xy)
    w = xy[:4]
    r = np.column_stack([w[:, 1] + 0.5, -w[:, 0], np.full(4, 0.1)])
    r[0] += 2e-4
    return CalibrationProfile(camera=cam, plane=plane,
                              workspace=WorkspaceMap(scale=0.8, rotation_rad=0.1,
                                                     offset_m=(0.01, 0.02),
                                                     bounds_m=(0, 0, 0.4, 0.6)),
                              robot=fit_robot_workspace(w, r), name="bench")


def test_save_load_round_trip_keeps_every_number(tmp_path):
    profile = _profile()
    path = profile.save(tmp_path / "bench.yaml")
    loaded = CalibrationProfile.load(path)
    np.testing.assert_array_equal(loaded.camera.K, profile.camera.K)
    np.testing.assert_array_equal(loaded.camera.dist, profile.camera.dist)
    np.testing.assert_array_equal(loaded.plane.T_camera_plane, profile.plane.T_camera_plane)
    np.testing.assert_array_equal(loaded.plane.pose_covariance, profile.plane.pose_covariance)
    assert loaded.workspace == profile.workspace
    np.testing.assert_array_equal(loaded.robot.T_robot_workspace, profile.robot.T_robot_workspace)
    np.testing.assert_allclose(loaded.robot.residuals_m, profile.robot.residuals_m)
    assert loaded.name == "bench"
    uv = np.array([[900.0, 500.0], [1200.0, 300.0]])
    np.testing.assert_array_equal(HandMapper(loaded).pixel_to_robot(uv),
                                  HandMapper(profile).pixel_to_robot(uv))
    text = path.read_text()
    assert "version: 1" in text and "length: m" in text


def test_second_save_keeps_the_previous_file_as_bak(tmp_path):
    path = tmp_path / "p.yaml"
    first = _profile()
    first.save(path)
    second = first.replace(workspace=WorkspaceMap(scale=2.0))
    second.save(path)
    assert CalibrationProfile.load(path).workspace.scale == 2.0
    assert CalibrationProfile.load(tmp_path / "p.yaml.bak").workspace.scale == 0.8
    assert sorted(p.name for p in tmp_path.iterdir()) == ["p.yaml", "p.yaml.bak"]
    assert path.stat().st_mode & 0o777 == 0o644  # readable like any file, not mkstemp's 0600


def test_a_corrupt_file_is_never_overwritten(tmp_path):
    path = tmp_path / "p.yaml"
    path.write_text("schema: handsfree-calibration\nversion: 1\ncamera: [not, a, map\n")
    before = path.read_bytes()
    with pytest.raises(ProfileError, match="refusing to overwrite"):
        _profile().save(path)
    assert path.read_bytes() == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["p.yaml"]


def _edited(tmp_path, edit) -> str:
    data = _profile().to_dict()
    edit(data)
    path = tmp_path / "edited.yaml"
    path.write_text(yaml.safe_dump(data))
    with pytest.raises(ProfileError) as err:
        CalibrationProfile.load(path)
    return str(err.value)


def _reflect(d):
    d["plane"]["T_camera_plane"][1] = [-v for v in d["plane"]["T_camera_plane"][1]]


def _set(section, key, value):
    def edit(d):
        d[section][key] = value
    return edit


@pytest.mark.parametrize("edit, words", [
    (_set("camera", "K_px", [[1, 0], [0, 1]]), ["camera.K_px", "shape (3, 3)"]),
    (_set("camera", "dist", [0, 0, 0, 0, float("nan")]), ["camera.dist", "NaN"]),
    (_reflect, ["plane.T_camera_plane", "det R"]),
    (_set("workspace", "scale", -1.0), ["workspace", "K_s"]),
    (_set("workspace", "scale", "big"), ["workspace.scale", "number"]),
    (_set("robot", "method", "magic"), ["robot.method", "rigid"]),
    (_set("units", "length", "mm"), ["units.length", "'m'"]),
    (lambda d: d.update(version=2), ["version", "reads version 1"]),
    (lambda d: d.pop("plane"), ["plane", "missing"]),
    (lambda d: d["robot"]["pairs"].update(points_r_m=[[0, 0, 0]]), ["robot.pairs.points_r_m"]),
])
def test_validation_errors_name_the_field(tmp_path, edit, words):
    message = _edited(tmp_path, edit)
    for word in words:
        assert word in message, message


def test_missing_and_non_yaml_files(tmp_path):
    with pytest.raises(ProfileError, match="does not exist"):
        CalibrationProfile.load(tmp_path / "nope.yaml")
    bad = tmp_path / "bad.yaml"
    bad.write_text("key: [unclosed\n")
    with pytest.raises(ProfileError, match="not valid YAML"):
        CalibrationProfile.load(bad)


def test_synthetic_profile_maps_the_image_centre_below_the_camera():
    T_camera_plane = look_at([0.2, 0.3, -1.0], [0.2, 0.3, 0.0], up=(0.0, -1.0, 0.0))
    T_robot_workspace = np.eye(4)
    T_robot_workspace[:3, 3] = [0.5, -0.2, 0.0]
    profile = CalibrationProfile.synthetic(
        K=np.array([[1000.0, 0.0, 960.0], [0.0, 1000.0, 540.0], [0.0, 0.0, 1.0]]),
        image_size=SIM_SIZE, T_camera_plane=T_camera_plane,
        T_robot_workspace=T_robot_workspace, workspace=WorkspaceMap(scale=0.5))
    p = HandMapper(profile).pixel_to_robot(np.array([[960.0, 540.0]]))
    np.testing.assert_allclose(p, [[0.5 + 0.1, -0.2 + 0.15, 0.0]], atol=1e-12)
    assert profile.robot.method == "given"


def test_plane_from_other_intrinsics_is_refused():
    profile = _profile()
    other = sim_camera(dist=np.zeros(5))
    with pytest.raises(InvalidInputError, match="intrinsics"):
        profile.replace(camera=other)
