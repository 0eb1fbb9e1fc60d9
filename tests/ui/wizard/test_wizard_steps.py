"""The wizard's steps driven from Python against a real viser server, real OpenCV and PlaCo.

The camera images come from the synthetic board renderer at known poses through a known
camera, so every step's result can be checked against the truth.
"""

from __future__ import annotations

import numpy as np
import pytest

from app.geometry import CalibrationProfile, CameraCalibration, WorkspaceMap, look_at
from app.geometry.master import WorkspaceMaster
from app.sim.board_poses import calibration_poses, table_pose
from app.sim.board_render import BoardScene, SimCamera, master_texture, render_board
from app.sim.tool import SimTool
from app.ui.wizard.calibration_wizard import CalibrationWizard, WizardConfig
from app.ui.wizard.plane import TARGETS, PlaneStep
from app.ui.wizard.robot import default_markers_w
from app.ui.wizard.state import WizardDraft, WizardLinks, WizardWorkspace

from .conftest import BOARD, rotation_angle_deg

K = np.array([[612.0, 0.0, 318.0], [0.0, 608.0, 243.0], [0.0, 0.0, 1.0]])
DIST = np.array([-0.08, 0.03, 0.0005, -0.0004, 0.0])
SIZE = (640, 480)
N_VIEWS = 8


@pytest.fixture(scope="module")
def scene_poses():
    """(calibration poses, table pose) of the board in front of the known camera."""
    return calibration_poses(BOARD, K, SIZE, N_VIEWS, dist=DIST, seed=5), table_pose(BOARD, K, SIZE)


@pytest.fixture()
def rig(server, sawyer, ik, scene_poses, tmp_path):
    """A wizard on a board scene, the sim Sawyer and an active profile on disk."""
    model, config, workspace = sawyer
    poses, T_table = scene_poses
    scene = BoardScene(BOARD, SimCamera(K, DIST, SIZE), poses + [T_table])
    active_path = tmp_path / "active.yaml"
    previous = CalibrationProfile.synthetic(
        np.array([[500.0, 0, 320], [0, 500.0, 240], [0, 0, 1]]), SIZE, T_table,
        workspace.T_robot_workspace, name="previous")
    previous.save(active_path)
    state = {"active": CalibrationProfile.load(active_path), "saved": []}

    def on_save(profile, path, _client_id):  # what the app does: write, then switch
        profile.save(path)
        state["saved"].append(profile)
        state["active"] = profile

    wizard = CalibrationWizard(
        server, WizardLinks(scene, SimTool(model, ik), get_profile=lambda: state["active"],
                            on_save=on_save, profile_dir=tmp_path),
        WizardWorkspace(default_markers_w(config.workspace.size_m),
                        T_robot_workspace_shown=workspace.T_robot_workspace,
                        size_m=config.workspace.size_m),
        WizardConfig(board=BOARD))
    yield wizard, scene, state, active_path, workspace
    wizard.close()


def _capture_all(wizard, scene, n=N_VIEWS):
    for i in range(n):
        scene.pose_index = i
        assert wizard.camera.capture() is not None, wizard.camera.message.text


@pytest.mark.slow
def test_camera_step_refuses_bad_views_and_recovers_the_known_intrinsics(rig):
    wizard, scene, state, active_path, _ = rig
    cam_step = wizard.camera
    assert cam_step.compute() is None
    assert cam_step.message.text.startswith("Problem: 0 views captured, at least 3")
    scene.visible = False
    assert cam_step.capture() is None
    assert "no charuco" in cam_step.message.text and "Capture view again" in cam_step.message.text
    scene.visible = True
    scene.pose_index = 0
    assert cam_step.capture() is not None
    assert cam_step.capture() is None, "the same view twice must be refused"
    assert "almost the same as view 1" in cam_step.message.text
    for i in range(1, N_VIEWS):
        scene.pose_index = i
        cam_step.capture()
    assert "Views: 8" in cam_step.gui.counter.content
    live = cam_step.live_view(scene())
    u, v = np.round(cam_step.views[-1].detection.image_px[0]).astype(int)
    assert not np.array_equal(live[v - 6:v + 7, u - 6:u + 7], scene()[v - 6:v + 7, u - 6:u + 7])
    assert cam_step.coverage().fraction >= 0.75

    camera = cam_step.compute()
    assert camera is not None and camera.rms < 0.2
    np.testing.assert_allclose([camera.fx, camera.fy], [K[0, 0], K[1, 1]], rtol=0.005)
    np.testing.assert_allclose([camera.cx, camera.cy], [K[0, 2], K[1, 2]], atol=1.5)
    assert "| view 3 |" in cam_step.gui.result.content

    cam_step.drop(3)
    assert [v.name for v in cam_step.views].count("view 3") == 0
    assert wizard.draft.camera.view_names == tuple(f"view {i}" for i in (1, 2, 4, 5, 6, 7, 8))
    cam_step.drop(3)
    assert cam_step.message.text.startswith("Problem: there is no view 3")

    cam_step.gui.cols.value = 9
    assert cam_step.views == [] and "cleared" in cam_step.message.text
    assert state["saved"] == [] and CalibrationProfile.load(active_path).name == "previous"


@pytest.mark.slow
def test_plane_step_needs_the_board_and_reproduces_its_pose(rig, scene_poses):
    wizard, scene, state, active_path, _ = rig
    before = active_path.read_bytes()
    _capture_all(wizard, scene)
    wizard.camera.compute()
    wizard.show_step(1)
    assert "Camera from step 1" in wizard.plane.gui.camera_note.content
    scene.visible = False
    assert wizard.plane.detect() is None
    assert wizard.plane.message.text.startswith("Problem: no charuco")
    assert "flat on the table" in wizard.plane.message.text
    scene.visible = True
    scene.pose_index = N_VIEWS  # the board lies on the table
    plane = wizard.plane.detect()
    assert plane is not None, wizard.plane.message.text
    T_true = scene_poses[1] @ np.diag([1.0, -1.0, -1.0, 1.0])  # H z up: y against the rows
    assert rotation_angle_deg(plane.T_camera_plane[:3, :3], T_true[:3, :3]) < 0.3
    assert np.linalg.norm(plane.T_camera_plane[:3, 3] - T_true[:3, 3]) < 0.003
    assert "Predicted error of a point" in wizard.plane.gui.result.content
    found = BOARD.detect(scene())
    np.testing.assert_allclose(plane.plane_to_pixel(found.object_m[:, :2] * [1.0, -1.0]),
                               found.image_px, atol=0.3)
    wizard.plane.gui.z_up.value = False
    board_frame = wizard.plane.detect()
    assert rotation_angle_deg(board_frame.T_camera_plane[:3, :3], scene_poses[1][:3, :3]) < 0.3

    # The live view draws H's origin where the true pose projects it.
    image = wizard.plane.live_view(scene())
    origin = BOARD.object_points()[:1]
    u, v = np.round(plane.plane_to_pixel(origin[:, :2])[0]).astype(int)
    assert not np.array_equal(image[v - 8:v + 9, u - 8:u + 9], scene()[v - 8:v + 9, u - 8:u + 9])
    assert active_path.read_bytes() == before and state["saved"] == []


@pytest.mark.slow
def test_plane_step_takes_the_printed_master_instead_of_the_board(server):
    master = WorkspaceMaster(np.array([[0.0, 0.0], [0.2, 0.0], [0.2, 0.14], [0.0, 0.14],
                                       [0.1, 0.07]]), np.arange(5), marker_m=0.04)
    T_true = look_at(np.array([0.15, -0.2, 0.6]), np.array([0.1, 0.07, 0.0]),
                     np.array([0.0, 1.0, 0.0]))
    image = render_board(None, K, DIST, SIZE, T_true, texture=master_texture(master))
    camera = CameraCalibration(K=K, dist=DIST, image_size=SIZE)
    frames = {"image": np.full_like(image, 90)}
    draft = WizardDraft(board=BOARD)
    step = PlaneStep(server, draft, lambda: frames["image"], lambda: (camera, "test"),
                     master=master)
    step.gui.target.value = TARGETS[1]
    assert not step.gui.z_up.visible
    assert step.detect() is None
    assert "found 0 of the master's 5 markers" in step.message.text
    assert "Lay the master flat on the table" in step.message.text
    frames["image"] = image
    plane = step.detect()
    assert plane is not None, step.message.text
    assert rotation_angle_deg(plane.T_camera_plane[:3, :3], T_true[:3, :3]) < 0.3
    assert np.linalg.norm(plane.T_camera_plane[:3, 3] - T_true[:3, 3]) < 0.003
    assert draft.plane is plane


def test_robot_step_rejects_collinear_markers_flags_an_outlier_and_fits_the_sim(rig):
    wizard, _, state, _, workspace = rig
    step = wizard.robot
    markers = step.markers_w
    wizard.show_step(2)
    for i in (0, 2, 4):  # M1, M3 and the centre lie on one diagonal
        reached = step.move_tool(workspace.to_robot(markers[i]))
        assert np.linalg.norm(reached - workspace.to_robot(markers[i])) < 1e-3
        step.record(i)
    assert step.fit() is None
    assert "collinear" in step.message.text and "record a marker off that line" in step.message.text
    for i in (1, 3):
        step.move_tool(workspace.to_robot(markers[i]))
        step.record(i)
    fit = step.fit()
    assert fit is not None and fit.rms_m < 1e-3
    T_true = workspace.T_robot_workspace
    assert rotation_angle_deg(fit.T_robot_workspace[:3, :3], T_true[:3, :3]) < 0.2
    assert np.linalg.norm(fit.T_robot_workspace[:3, 3] - T_true[:3, 3]) < 1e-3
    assert "| M5 |" in step.gui.table.content and "outlier" not in step.gui.table.content

    # A marker recorded 3 cm off is called out as an outlier, in the table and the message.
    off = workspace.to_robot(markers[1]) + np.array([0.0, 0.03, 0.0])
    step.move_tool(off)
    step.record(1)
    assert step.fit() is not None
    assert "Outlier: M2" in step.message.text and "**outlier**" in step.gui.table.content
    assert state["saved"] == []


@pytest.mark.slow
def test_save_writes_atomically_switches_the_profile_and_edits_K_s_live(rig):
    wizard, scene, state, active_path, workspace = rig
    previous_bytes = active_path.read_bytes()
    wizard.show_step(3)
    wizard.save.gui.name.value = "../escape"
    assert wizard.save.save() is None and "cannot be used" in wizard.save.message.text
    # A camera recalibrated but the plane not redone: the plane belongs to other intrinsics.
    _capture_all(wizard, scene, 4)
    wizard.camera.compute()
    wizard.save.gui.name.value = "active"
    assert wizard.save.save() is None
    assert "do step 2 (Plane H) again" in wizard.save.message.text
    assert active_path.read_bytes() == previous_bytes and state["saved"] == []

    scene.pose_index = N_VIEWS
    assert wizard.plane.detect() is not None
    previews = []
    wizard.save._on_preview = previews.append
    wizard.save.gui.scale.value = 1.5
    wizard.save.gui.offset_mm.value = (20.0, -10.0)
    assert previews and previews[-1].workspace.scale == pytest.approx(1.5)
    assert previews[-1].workspace.offset_m == pytest.approx((0.02, -0.01))
    hand_px = np.array([[300.0 + 3 * k, 250.0 + 2 * k] for k in range(21)])
    wizard.save.draw_hand(hand_px)
    first = wizard.save.mapped_hand_R.copy()
    wizard.save.gui.scale.value = 2.0
    moved = wizard.save.mapped_hand_R
    assert np.abs(moved - first).max() > 1e-3, "the mapped hand must follow K_s"

    path = wizard.save.save()
    # saved; this offset maps the hand outside W, so the step does not call it ready
    assert path == active_path and "saved to" in wizard.save.message.text
    assert "not ready" in wizard.save.message.text
    assert active_path.with_name("active.yaml.bak").read_bytes() == previous_bytes
    loaded = CalibrationProfile.load(active_path)
    assert loaded.workspace == WorkspaceMap(scale=2.0, offset_m=(0.02, -0.01))
    assert len(state["saved"]) == 1 and state["active"] is state["saved"][0]
    np.testing.assert_allclose(loaded.camera.K, state["saved"][0].camera.K)
    # The robot part was not redone: it is kept from the previous profile.
    np.testing.assert_allclose(loaded.robot.T_robot_workspace, workspace.T_robot_workspace)
