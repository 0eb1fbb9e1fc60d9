"""The IK's robot (our URDF, yourdfpy FK) and the physics' robot (robosuite's MJCF with the
Rethink gripper attached by MjSpec) put the flange and the tool point at the same place.

Where they differ: the URDF's flange ``right_hand`` sits 0.0245 m out of ``right_l6``
(Rethink's URDF), robosuite's 0.024 m; so both points differ by 0.5 mm along the flange's
axis, whatever the joints. The joint limits differ by up to 0.0088 rad (e.g. right_j1
−3.8095 in the MJCF, −3.8183 in the URDF); the vectors below lie inside both.
"""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from app.physics.scene import ARM_JOINTS, FLANGE_BODY

pytestmark = pytest.mark.slow  # each builds or runs the physics scene for seconds


def _mj_points(scene, q: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    data = mujoco.MjData(scene.model)
    data.qpos[scene.arm_qpos] = q
    mujoco.mj_kinematics(scene.model, data)
    return (data.xpos[scene.flange_body].copy(), data.site_xpos[scene.tool_site].copy(),
            data.xmat[scene.flange_body].reshape(3, 3).copy())


def test_tool_point_and_flange_agree_within_2_mm_on_200_joint_vectors(scene, sawyer_model):
    m = scene.model
    jids = [mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, j) for j in ARM_JOINTS]
    lower = np.maximum(sawyer_model.lower, m.jnt_range[jids, 0])
    upper = np.minimum(sawyer_model.upper, m.jnt_range[jids, 1])
    rng = np.random.default_rng(24)
    flange_err, tool_err, axis_err = [], [], []
    for q in rng.uniform(lower, upper, size=(200, 7)):
        flange, tool, R_flange = _mj_points(scene, q)
        T_flange = sawyer_model.fk(q, FLANGE_BODY)
        flange_err.append(np.linalg.norm(flange - T_flange[:3, 3]))
        tool_err.append(np.linalg.norm(tool - sawyer_model.tool_position(q)))
        axis_err.append(np.arccos(np.clip(R_flange[:, 2] @ T_flange[:3, 2], -1, 1)))
    assert max(flange_err) < 0.002 and max(tool_err) < 0.002, (max(flange_err), max(tool_err))
    # the documented difference: 0.5 mm along the flange axis, the same everywhere
    assert np.allclose(flange_err, 0.0005, atol=5e-5)
    assert np.allclose(tool_err, 0.0005, atol=5e-5)
    assert max(axis_err) < 1e-3                         # the flange's axis points the same way


def test_a_joint_vector_that_moves_the_urdf_moves_the_mjcf_alike(scene, sawyer_model):
    home = sawyer_model.home_q
    bent = home + np.array([0.4, -0.3, 0.2, -0.3, 0.5, 0.4, 0.0])
    _, tool_home, _ = _mj_points(scene, home)
    _, tool_bent, _ = _mj_points(scene, bent)
    moved_mj = tool_bent - tool_home
    moved_urdf = sawyer_model.tool_position(bent) - sawyer_model.tool_position(home)
    assert np.linalg.norm(moved_mj) > 0.1
    assert np.linalg.norm(moved_mj - moved_urdf) < 0.002
