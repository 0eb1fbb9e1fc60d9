"""Step 4 after a new table plane: the hand maps inside W with the defaults, the user can
centre it on W, and saving leaves the deadman alone."""

from __future__ import annotations

import shutil

import numpy as np
from conftest import free_port, without_robot_meshes

from app.config import DEFAULT_PROFILE, AppConfig, ServerConfig, SourceConfig
from app.types import INDEX_TIP
from app.ui import TeleopApp

from .test_wizard_steps import N_VIEWS, rig, scene_poses  # noqa: F401 - fixtures


def test_a_new_plane_starts_centred_on_w_and_the_hand_can_be_centred(rig):  # noqa: F811
    wizard, scene, _state, _path, _workspace = rig
    scene.pose_index = N_VIEWS  # the board on the table: H's origin is its corner
    assert wizard.plane.detect() is not None
    wizard.show_step(3)
    mapping = wizard.draft.mapping
    assert mapping is not None and "maps to W's centre" in wizard.save.message.text
    plane = wizard.draft.plane
    markers = wizard.robot.markers_w
    centre_w = (markers.min(axis=0) + markers.max(axis=0)) / 2
    w, h = plane.camera.image_size
    middle_h = plane.pixel_to_plane(np.array([[w / 2, h / 2]]))[:, :2]
    np.testing.assert_allclose(mapping.plane_to_workspace(middle_h)[0], centre_w, atol=1e-5)

    hand_px = np.array([[120.0 + 2 * k, 90.0 + 3 * k] for k in range(21)])
    wizard.save.draw_hand(hand_px)
    offset = wizard.save.centre(use_hand=True)
    assert offset is not None and "where the fingertip went" in wizard.save.message.text
    mapper = wizard.save._draft.mapping
    hand_h = plane.pixel_to_plane(hand_px[INDEX_TIP:INDEX_TIP + 1])[:, :2]  # targets' point
    np.testing.assert_allclose(mapper.plane_to_workspace(hand_h)[0], centre_w, atol=1e-5)
    path = wizard.save.save()
    assert path is not None and "Teleoperation is ready" in wizard.save.message.text


def test_centring_takes_where_the_hand_works_and_ready_needs_it_inside_w(rig):  # noqa: F811
    wizard, scene, _state, _path, _workspace = rig
    scene.pose_index = N_VIEWS
    assert wizard.plane.detect() is not None
    wizard.show_step(3)
    step, plane = wizard.save, wizard.draft.plane
    markers = wizard.robot.markers_w
    centre_w = (markers.min(axis=0) + markers.max(axis=0)) / 2
    shape = np.array([[2.0 * k, 3.0 * k] for k in range(21)]) - [16.0, 24.0]  # tip at 0
    works_at = np.array([320.0, 240.0])
    # a hand that works around a point, dwelling on one side (where a median would go)
    angles = list(np.linspace(0.0, 2 * np.pi, 12, endpoint=False)) + [0.0] * 12
    for angle in angles:
        step.draw_hand(shape + works_at + 80.0 * np.array([np.cos(angle), np.sin(angle)]))
    assert step.centre(use_hand=True) is not None
    assert "the middle of where the fingertip went" in step.message.text, step.message.text
    mapping = wizard.draft.mapping

    def to_w(uv_px):
        return mapping.plane_to_workspace(plane.pixel_to_plane(np.reshape(uv_px, (1, 2)))[:, :2])[0]
    np.testing.assert_allclose(to_w(works_at), centre_w, atol=5e-3)  # 5–95 % of 24 views
    assert np.linalg.norm(to_w(works_at + [80.0, 0.0]) - centre_w) > 5e-3, \
        "centred where the hand dwelt (and was last), not on the middle of its range"
    outside, of = step.clipped()
    assert outside == 0 and of == len(angles), (outside, of)
    # the offset pushed far off: most targets clipped, so saving does not say "ready"
    step.gui.offset_mm.value = (3000.0, 3000.0)
    step.draw_hand(shape + works_at)
    assert step.outside.visible
    assert step.save() is not None
    assert "not ready" in step.message.text and "Teleoperation is ready" not in \
        step.message.text, step.message.text
    assert step.centre(use_hand=True) is not None and not step.outside.visible
    assert step.save() is not None and "Teleoperation is ready" in step.message.text


def test_saving_in_the_app_never_changes_enable(tmp_path):
    active = tmp_path / "default.yaml"
    shutil.copy(DEFAULT_PROFILE, active)
    with without_robot_meshes():  # the wizard is under test, not the meshes
        app = TeleopApp(AppConfig(server=ServerConfig(port=free_port(), api_port=0),
                                  source=SourceConfig(spec="demo", fps=10.0), profile=active))
        app.start()
    try:
        assert app.arbiter.take_viewer(1)    # Save is viewer #1's, in control
        for enabled in (True, False):
            app.teleop.set_enabled(enabled)
            app.wizard.show_step(3)
            app.wizard.save.gui.name.value = f"kept_{enabled}"
            assert app.wizard.save.save(client_id=1) is not None, app.wizard.save.message.text
            assert app.robot.enabled is enabled
    finally:
        app.stop()


def test_step_4_warns_in_red_while_the_hand_maps_outside_w():
    with without_robot_meshes():  # the wizard is under test, not the meshes
        app = TeleopApp(AppConfig(server=ServerConfig(port=free_port(), api_port=0),
                                  source=SourceConfig(spec="demo", fps=10.0)))
        app.start()
    try:
        save = app.wizard.save
        app.wizard.show_step(3)
        hand_px = np.array([[300.0 + 2 * k, 220.0 + 2 * k] for k in range(21)])
        save.draw_hand(hand_px)
        assert not save.outside.visible, "the demo's own profile maps this hand inside W"
        save.gui.offset_mm.value = (0.0, -700.0)  # W moved a pane's height away
        save.draw_hand(hand_px)
        assert save.outside.visible and "outside" in save.outside.content
        assert "#c81e1e" in save.outside.content
        save.centre(use_hand=True)
        assert not save.outside.visible
    finally:
        app.stop()


def test_a_failed_retry_keeps_the_good_result_in_view(server):
    from app.ui.wizard.state import StepMessage

    with server.gui.add_folder("step"):
        server.gui.add_button("Detect")
        message = StepMessage(server)
    message.ok("plane fitted to 24 corners, RMS 0.2 px")
    message.error("no board found in the image")
    shown = message._handle.content
    assert shown.startswith("Problem: no board found")
    assert "The last good result is kept: Done: plane fitted" in shown
    assert message._handle.order < 0, "the result line sorts first in its step"


def test_a_board_held_up_in_the_air_is_not_taken_for_the_table(rig, scene_poses):  # noqa: F811
    wizard, scene, _state, _path, _workspace = rig
    poses, T_table = scene_poses
    tilts = [np.degrees(np.arccos(abs(T[:3, 2] @ T_table[:3, 2]))) for T in poses]
    held_up = int(np.argmax(tilts))
    assert tilts[held_up] > 25.0
    scene.pose_index = held_up
    assert wizard.plane.detect() is None
    assert "tilted" in wizard.plane.message.text and "I moved the camera" in wizard.plane.message.text
    assert wizard.draft.plane is None
    wizard.plane.camera_moved.value = True  # the user moved the camera: any angle goes
    assert wizard.plane.detect() is not None
    wizard.plane.camera_moved.value = False
    scene.pose_index = N_VIEWS  # back on the table: near the last plane, but tilted from it
    assert wizard.plane.detect() is None


def test_step_3_snaps_the_sim_tool_to_a_marker_and_jogs_along_w(rig):  # noqa: F811
    wizard, _scene, _state, _path, workspace = rig
    jog = wizard.jog
    assert jog is not None, "the sim's step 3 offers snap and jog"
    wizard.show_step(2)
    wizard.robot.gui.marker.value = wizard.robot.label(4)  # the centre marker
    reached = jog.snap_to_marker()
    expected = workspace.to_robot(wizard.robot.markers_w[4])
    assert reached is not None and np.linalg.norm(reached - expected) < 1e-3
    jog.step_mm.value = 20.0
    after = jog.jog_by(1)  # +x along W
    moved_w = workspace.to_workspace(after) - workspace.to_workspace(reached)
    np.testing.assert_allclose(moved_w, [0.02, 0.0, 0.0], atol=1e-3)
    wizard.robot.record(4)
    assert 4 in wizard.robot.recorded
    assert wizard.robot.gui.marker.value != wizard.robot.label(4), "the marker advances"
