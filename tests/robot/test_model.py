"""The Sawyer description, robot.yaml loading, URI resolution and FK cross-checks."""

from __future__ import annotations

import textwrap
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from app.errors import ConfigError
from app.robot import IKSolver, RobotConfig, RobotModel, Workspace, find_package, resolve_uri

# right_j0..6 limits and speeds of Rethink's sawyer_description
REFERENCE_LIMITS = [(-3.0503, 3.0503), (-3.8183, 2.2824), (-3.0514, 3.0514), (-3.0514, 3.0514),
                    (-2.9842, 2.9842), (-2.9842, 2.9842), (-4.7104, 4.7104)]


PI_2 = 1.57079632679  # as Rethink writes it

# parent, child, origin xyz, origin rpy, velocity limit, effort (the same table)
REFERENCE_CHAIN = [
    ("right_arm_base_link", "right_l0", (0, 0, 0.08), (0, 0, 0), 1.74, 80),
    ("right_l0", "right_l1", (0.081, 0.05, 0.237), (-PI_2, PI_2, 0), 1.328, 80),
    ("right_l1", "right_l2", (0, -0.14, 0.1425), (PI_2, 0, 0), 1.957, 40),
    ("right_l2", "right_l3", (0, -0.042, 0.26), (-PI_2, 0, 0), 1.957, 40),
    ("right_l3", "right_l4", (0, -0.125, -0.1265), (PI_2, 0, 0), 3.485, 9),
    ("right_l4", "right_l5", (0, 0.031, 0.275), (-PI_2, 0, 0), 3.485, 9),
    ("right_l5", "right_l6", (0, -0.11, 0.1053), (-PI_2, -0.17453, 3.1416), 4.545, 9),
]


def test_sawyer_joint_origins_match_the_reference(model):
    from scipy.spatial.transform import Rotation

    for i, (parent, child, xyz, rpy, vel, effort) in enumerate(REFERENCE_CHAIN):
        joint = model.urdf.joint_map[f"right_j{i}"]
        assert (joint.parent, joint.child, joint.type) == (parent, child, "revolute")
        assert np.allclose(joint.axis, [0, 0, 1])
        assert np.allclose(joint.origin[:3, 3], xyz)
        assert np.allclose(joint.origin[:3, :3], Rotation.from_euler("xyz", rpy).as_matrix())
        assert (joint.limit.velocity, joint.limit.effort) == (vel, effort)
    hand = model.urdf.joint_map["right_hand_fixed"]
    assert hand.child == "right_hand" and np.allclose(hand.origin[:3, 3], [0, 0, 0.0245])
    assert np.allclose(hand.origin[:3, :3], Rotation.from_euler("z", 1.570796).as_matrix())


def test_the_tool_point_sits_between_the_fingertips(model):
    """The tool frame is 0.109 m out of the flange along its +z, its axes the flange's."""
    rng = np.random.default_rng(4)
    for _ in range(20):
        q = rng.uniform(model.lower, model.upper)
        flange, tip = model.fk(q, "right_hand"), model.fk(q)
        np.testing.assert_allclose(tip[:3, 3], flange[:3, 3] + 0.109 * flange[:3, 2], atol=1e-12)
        np.testing.assert_allclose(tip[:3, :3], flange[:3, :3], atol=1e-12)


def test_sawyer_chain_matches_the_reference(model, sawyer):
    assert model.joint_names == tuple(f"right_j{i}" for i in range(7))
    assert np.allclose(np.c_[model.lower, model.upper], REFERENCE_LIMITS)
    assert sawyer.tool_frame == "right_gripper_tip"
    assert model.base_frame == "base"
    urdf = model.urdf
    assert "head" in urdf.link_map and "pedestal" in urdf.link_map
    # Every moving link has a visual and positive mass, so viewers and pinocchio are happy.
    for i in range(7):
        link = urdf.link_map[f"right_l{i}"]
        assert link.visuals and link.inertial.mass > 0
    colours = {tuple(np.round(m.color.rgba, 2)) for m in urdf.robot.materials if m.color}
    assert (0.5, 0.1, 0.1, 1.0) in colours and (0.75, 0.75, 0.75, 1.0) in colours


def test_placo_fk_agrees_with_yourdfpy(model, ik):
    rng = np.random.default_rng(1)
    for _ in range(100):
        q = rng.uniform(model.lower, model.upper)
        T_placo = ik.tool_transform(q)
        T_yourdfpy = model.fk(q)
        assert np.abs(T_placo[:3, 3] - T_yourdfpy[:3, 3]).max() < 1e-6
        assert np.abs(T_placo[:3, :3] - T_yourdfpy[:3, :3]).max() < 1e-6


def test_tool_jacobian_matches_finite_differences(model, ik):
    q = model.home_q
    J = ik.tool_jacobian(q)
    eps = 1e-6
    J_fd = np.stack([(model.tool_position(q + eps * e) - model.tool_position(q - eps * e))
                     / (2 * eps) for e in np.eye(7)], axis=1)
    assert np.abs(J - J_fd).max() < 1e-6


def test_home_puts_the_tool_in_front_of_w(model, workspace):
    p_W = workspace.to_workspace(model.tool_position(model.home_q))
    w, h = workspace.size_m
    assert 0 < p_W[0] < w and 0 < p_W[1] < h          # over the pane
    assert 0.05 < p_W[2] < 0.2                         # on the robot's side, near it
    axis = model.fk(model.home_q)[:3, 2]
    assert axis @ -workspace.normal_R > 0.999         # pointing into the pane


def test_workspace_frame_is_a_vertical_pane_in_front(workspace):
    assert workspace.size_m == (0.45, 0.70)
    assert np.allclose(workspace.normal_R, [-1, 0, 0])    # faces the robot
    corners = workspace.corners_R
    assert np.all(corners[:, 0] > 0.5)                     # in front of the robot
    assert np.ptp(corners[:, 2]) == pytest.approx(0.70)    # 0.70 m tall
    assert np.ptp(corners[:, 1]) == pytest.approx(0.45)    # 0.45 m wide
    p = np.array([0.1, 0.2, 0.05])
    assert np.allclose(workspace.to_workspace(workspace.to_robot(p)), p)


def _write_yaml(tmp_path: Path, sawyer_dir: Path, **changes) -> Path:
    import yaml

    data = yaml.safe_load((sawyer_dir / "robot.yaml").read_text())
    data["urdf"] = str(sawyer_dir / "sawyer.urdf")
    for key, value in changes.items():
        data[key] = value
    path = tmp_path / "robot.yaml"
    path.write_text(yaml.safe_dump(data))
    return path


@pytest.mark.parametrize("changes, words", [
    ({"home_q": [0.0] * 6}, "home_q"),
    ({"velocity_limits": [1.0] * 6 + [-1.0]}, "positive"),
    ({"joint_names": ["right_j0", "nope"] + [f"right_j{i}" for i in range(2, 7)]}, "nope"),
    ({"tool_frame": "flange"}, "right_hand"),
    ({"workspace": {"origin_m": [0, 0, 0], "x_axis": [1, 0, 0], "y_axis": [1, 1, 0],
                    "size_m": [0.4, 0.7]}}, "orthogonal"),
    ({"home_q": [9.0] * 7}, "outside the joint limits"),
    ({"tool_speed_limt": 0.1}, "unknown field 'tool_speed_limt'; valid fields: .*tool_speed_limit"),
    ({"workspace": {"origin_m": [0, 0, 0], "x_axis": [0, 1, 0], "y_axis": [0, 0, 1],
                    "size_m": [0.4, 0.7], "margin": 0.1}}, "unknown field 'margin'"),
])
def test_bad_robot_yaml_gets_a_clear_error(tmp_path, sawyer, changes, words):
    path = _write_yaml(tmp_path, sawyer.urdf_path.parent, **changes)
    with pytest.raises(ConfigError, match=words):
        RobotModel(RobotConfig.from_yaml(path))


@pytest.mark.parametrize("text, words", [
    ("<robot name='x'><link name='a'>", "cannot read URDF"),
    ("<sdf version='1.6'/>", "not a URDF"),
])
def test_broken_urdf_gets_a_clear_error(tmp_path, sawyer, text, words):
    urdf = tmp_path / "broken.urdf"
    urdf.write_text(text)
    path = _write_yaml(tmp_path, sawyer.urdf_path.parent)
    with pytest.raises(ConfigError, match=words):
        RobotModel(RobotConfig.from_yaml(path, urdf=urdf))


def test_unknown_robot_lists_the_choices():
    with pytest.raises(ConfigError, match="sawyer"):
        RobotConfig.named("ur5")


TWO_LINK = """\
<robot name="arm2">
  <link name="root"/>
  <link name="upper">
    <visual><geometry><mesh filename="package://arm2_description/meshes/upper.stl"/></geometry></visual>
    <inertial><mass value="1"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial>
  </link>
  <link name="tip">
    <visual><geometry><mesh filename="meshes/tip.stl"/></geometry></visual>
    <inertial><mass value="0.1"/><inertia ixx="0.001" ixy="0" ixz="0" iyy="0.001" iyz="0" izz="0.001"/></inertial>
  </link>
  <joint name="j1" type="revolute"><parent link="root"/><child link="upper"/>
    <origin xyz="0 0 0.1"/><axis xyz="0 1 0"/><limit lower="-2" upper="2" velocity="1" effort="1"/></joint>
  <joint name="j2" type="revolute"><parent link="upper"/><child link="tip"/>
    <origin xyz="0 0 0.3"/><axis xyz="0 1 0"/><limit lower="-2" upper="2" velocity="1" effort="1"/></joint>
  <link name="tool"/>
  <joint name="tool_fixed" type="fixed"><parent link="tip"/><child link="tool"/><origin xyz="0 0 0.2"/></joint>
</robot>
"""

STL = "solid t\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 0.01 0 0\nvertex 0 0.01 0\nendloop\nendfacet\nendsolid t\n"


@pytest.fixture()
def ros_workspace(tmp_path):
    """A ROS-1-style workspace src/arm2_description (package.xml, meshes) + a URDF elsewhere."""
    pkg = tmp_path / "src" / "nested" / "arm2_description"
    (pkg / "meshes").mkdir(parents=True)
    (pkg / "package.xml").write_text("<package><name>arm2_description</name></package>")
    (pkg / "meshes" / "upper.stl").write_text(STL)
    robot_dir = tmp_path / "robot"
    (robot_dir / "meshes").mkdir(parents=True)
    (robot_dir / "meshes" / "tip.stl").write_text(STL)
    (robot_dir / "arm2.urdf").write_text(TWO_LINK)
    (robot_dir / "robot.yaml").write_text(textwrap.dedent("""\
        name: arm2
        urdf: arm2.urdf
        tool_frame: tool
        joint_names: [j1, j2]
        home_q: [0.3, 0.6]
        velocity_limits: [1.0, 1.0]
        acceleration_limits: [2.0, 2.0]
        workspace:
          origin_m: [0.2, -0.1, 0.1]
          x_axis: [0, 1, 0]
          y_axis: [0, 0, 1]
          size_m: [0.2, 0.2]
        """))
    return tmp_path, pkg, robot_dir


def test_package_uris_resolve_through_ros_and_ament_paths(ros_workspace, tmp_path):
    root, pkg, robot_dir = ros_workspace
    env = {"ROS_PACKAGE_PATH": str(root / "src")}
    assert find_package("arm2_description", env) == pkg
    path = resolve_uri("package://arm2_description/meshes/upper.stl", robot_dir, env)
    assert path == pkg / "meshes" / "upper.stl"
    assert resolve_uri("meshes/tip.stl", robot_dir, {}) == robot_dir / "meshes" / "tip.stl"
    share = tmp_path / "install" / "share" / "arm2_description"
    (share / "meshes").mkdir(parents=True)
    (share / "meshes" / "upper.stl").write_text(STL)
    env2 = {"AMENT_PREFIX_PATH": f"/nonexistent:{tmp_path / 'install'}"}
    assert resolve_uri("package://arm2_description/meshes/upper.stl", robot_dir, env2) \
        == share / "meshes" / "upper.stl"
    with pytest.raises(ConfigError, match="ROS_PACKAGE_PATH"):
        resolve_uri("package://missing_pkg/x.stl", robot_dir, env)
    with pytest.raises(ConfigError, match="not found"):
        resolve_uri("meshes/none.stl", robot_dir, env)


def test_another_robot_through_urdf_option(ros_workspace, monkeypatch):
    root, pkg, robot_dir = ros_workspace
    monkeypatch.setenv("ROS_PACKAGE_PATH", str(root / "src"))
    moved = robot_dir / "copy.urdf"
    moved.write_text(TWO_LINK)
    config = RobotConfig.from_yaml(robot_dir / "robot.yaml", urdf=moved)
    assert config.urdf_path == moved
    assert RobotConfig.load(robot_dir, urdf=moved) == config       # --robot DIR --urdf PATH
    assert RobotConfig.load(robot_dir / "robot.yaml").urdf_path == robot_dir / "arm2.urdf"
    assert RobotConfig.load("sawyer").name == "sawyer"
    with pytest.raises(ConfigError, match="valid choices: sawyer"):
        RobotConfig.load("arm2")
    model = RobotModel(config)
    display = model.load_display_urdf()          # meshes found through both routes
    assert len(display.scene.geometry) == 2
    ik = IKSolver(model)
    q = np.array([0.3, -0.4])
    assert np.allclose(ik.fk(q), model.tool_position(q), atol=1e-9)
    target = model.tool_position(np.array([0.5, 0.5]))
    result = ik.solve(target, model.home_q)
    assert result.reached and result.error_m < 1e-3


def test_with_workspace_replaces_w(sawyer):
    w = replace(sawyer.workspace, size_m=(0.3, 0.3))
    assert Workspace(sawyer.with_workspace(w).workspace).size_m == (0.3, 0.3)
