"""One kinematics: our Sawyer URDF's flange against Rethink's own description."""

from __future__ import annotations

import numpy as np
import pytest
import yourdfpy
from scipy.spatial.transform import Rotation

from app.robot.description import package_env
from app.robot.urdf import filename_handler

JOINTS = [f"right_j{i}" for i in range(7)]


def _rethink_right_hand() -> np.ndarray:
    """T_l6_hand: Rethink's fixed ``right_hand`` joint (sawyer_base.urdf.xacro: xyz 0 0
    0.0245, rpy 0 0 1.570796); the trimmed URDF in the wheel stops at ``right_l6``."""
    T = np.eye(4)
    T[:3, :3] = Rotation.from_euler("xyz", [0.0, 0.0, 1.570796]).as_matrix()
    T[2, 3] = 0.0245
    return T


@pytest.mark.slow
def test_flange_agrees_with_rethinks_urdf_on_1000_random_joint_vectors(sawyer_meshes, model):
    rethink = sawyer_meshes / "sawyer_description" / "urdf" / "sawyer_arm.urdf"
    theirs = yourdfpy.URDF.load(str(rethink), load_meshes=False, load_collision_meshes=False,
                                build_collision_scene_graph=False,
                                filename_handler=filename_handler(rethink,
                                                                  package_env(sawyer_meshes)))
    assert theirs.base_link == "right_arm_base_link"
    np.testing.assert_array_equal(model.urdf.get_transform("right_arm_base_link", "base"),
                                  np.eye(4))
    lower = np.array([theirs.joint_map[j].limit.lower for j in JOINTS])
    upper = np.array([theirs.joint_map[j].limit.upper for j in JOINTS])
    np.testing.assert_array_equal(np.c_[lower, upper], np.c_[model.lower, model.upper])
    T_l6_hand = _rethink_right_hand()
    rng = np.random.default_rng(2026)
    worst_m = worst_rad = 0.0
    for q in rng.uniform(lower, upper, size=(1000, 7)):
        theirs.update_cfg(dict(zip(JOINTS, q)))
        T_theirs = theirs.get_transform("right_l6", "right_arm_base_link") @ T_l6_hand
        T_ours = model.fk(q, "right_hand")
        worst_m = max(worst_m, float(np.linalg.norm(T_theirs[:3, 3] - T_ours[:3, 3])))
        worst_rad = max(worst_rad, Rotation.from_matrix(
            T_theirs[:3, :3].T @ T_ours[:3, :3]).magnitude())
    assert worst_m < 1e-6 and worst_rad < 1e-6, (worst_m, worst_rad)

