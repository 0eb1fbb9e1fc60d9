"""The robot the page draws: Rethink's meshes when fetched, simple shapes otherwise, the
gripper's fingers following the pinch state, the arm's kinematics untouched."""

from __future__ import annotations

import numpy as np
import pytest

from app.robot.display import load_display_robot

pytestmark = pytest.mark.slow  # each test loads the meshes (about 1 s)

FINGERS = ("right_gripper_l_finger_joint", "right_gripper_r_finger_joint")


@pytest.fixture()
def no_meshes(tmp_path, monkeypatch, model_paths):
    """An environment where nothing was fetched: an empty cache, no ROS packages (the hand
    models still found where they are)."""
    monkeypatch.setenv("HANDSFREE_MODEL_DIR", str(next(iter(model_paths.values())).parent))
    monkeypatch.setenv("HANDSFREE_CACHE_DIR", str(tmp_path))
    monkeypatch.setenv("ROS_PACKAGE_PATH", "")
    monkeypatch.delenv("AMENT_PREFIX_PATH", raising=False)


def _faces(display) -> dict[str, int]:
    return {name: len(mesh.faces) for name, mesh in display.urdf.scene.geometry.items()}


def test_rethinks_meshes_are_drawn_when_fetched(model, sawyer_meshes):
    display = load_display_robot(model)
    assert display.real_meshes and "Rethink" in display.note
    links = {display.urdf.scene.graph.transforms.parents[g] for g in display.urdf.scene.geometry}
    for link in ("right_l0", "right_l4", "right_l6", "pedestal", "right_gripper_base",
                 "right_gripper_l_finger", "right_gripper_r_finger_tip"):
        assert any(link in node for node in links), link
    assert sum(_faces(display).values()) > 100_000     # real meshes, not boxes


def test_without_the_meshes_the_simple_shapes_stay_and_the_note_says_how(model, no_meshes):
    display = load_display_robot(model)
    assert not display.real_meshes
    assert "handsfree robots fetch sawyer" in display.note
    assert sum(_faces(display).values()) < 20_000
    assert set(FINGERS) <= set(display.urdf.actuated_joint_names)   # the gripper still opens


@pytest.mark.parametrize("meshes", ["real", "simple"])
def test_the_arm_moves_exactly_as_the_kinematic_model(model, meshes, request):
    request.getfixturevalue("sawyer_meshes" if meshes == "real" else "no_meshes")
    display = load_display_robot(model)
    rng = np.random.default_rng(7)
    for _ in range(50):
        q = rng.uniform(model.lower, model.upper)
        display.urdf.update_cfg(display.cfg(q, gripper_closed=bool(rng.integers(2))))
        np.testing.assert_allclose(display.urdf.get_transform("right_gripper_tip", "base"),
                                   model.fk(q), atol=1e-12)


def test_fingers_open_and_close_with_the_gripper_and_the_tool_point_is_between_them(
        model, sawyer_meshes):
    display = load_display_robot(model)

    def tips(closed: bool) -> np.ndarray:
        display.urdf.update_cfg(display.cfg(model.home_q, closed))
        return np.array([display.urdf.get_transform(f"right_gripper_{s}_finger_tip",
                                                    "right_gripper_tip")[:3, 3]
                         for s in ("l", "r")])

    import trimesh

    tip_z = trimesh.load(sawyer_meshes / "rethink_gripper" / "meshes" / "half_round_tip.stl"
                         ).bounds[:, 2]                   # the fingertip's extent along z
    opened, closed = tips(False), tips(True)
    gap_open, gap_closed = opened[0, 1] - opened[1, 1], closed[0, 1] - closed[1, 1]
    assert gap_open > 0.09 and 0.02 < gap_closed < 0.04 and gap_open - gap_closed > 0.06
    for state in (opened, closed):
        assert np.allclose(state[:, 0], 0) and np.allclose(state[0, 1], -state[1, 1])
        # the tool point lies on the line between the fingertips, within their length
        assert state[0, 2] + tip_z[0] < 0.0 < state[0, 2] + tip_z[1]
