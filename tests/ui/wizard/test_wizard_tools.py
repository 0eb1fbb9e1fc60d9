"""The robot links the Robot step reads and moves: the app's controller, and a real arm's
joint state."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest
from conftest import wait_until

from app.errors import CalibrationError
from app.robot.bridges.sim import SimBridge
from app.robot.controller import Mode, RobotController
from app.robot.tool_links import ControllerTool, JointStateTool
from app.sim.tool import SimTool
from app.ui.wizard.calibration_wizard import CalibrationWizard
from app.ui.wizard.robot import RobotStep, default_markers_w
from app.ui.wizard.state import WizardDraft, WizardLinks, WizardWorkspace


def test_controller_tool_moves_the_arm_through_the_running_control_loop(sawyer):
    model, config, workspace = sawyer
    controller = RobotController(model, workspace, SimBridge())
    controller.start()
    try:
        tool = ControllerTool(controller, timeout_s=15.0)
        marker = workspace.to_robot(default_markers_w(config.workspace.size_m)[4])
        reached = tool.move_tool_to(marker)
        assert np.linalg.norm(reached - marker) < 1e-3
        assert np.linalg.norm(controller.state.measured_q - controller.state.q) < 1e-9
        wait_until(lambda: controller.state.mode is not Mode.FOLLOW, 1.0,
                   "the wizard releasing the arm")
    finally:
        controller.stop()


@pytest.mark.slow
def test_controller_tool_is_not_fooled_by_the_arm_resting_at_an_earlier_target(sawyer):
    model, config, workspace = sawyer
    markers = [workspace.to_robot(m) for m in default_markers_w(config.workspace.size_m)]
    # the centre M5 first (10 cm from home), then a corner M1 (35 cm away)
    controller = RobotController(model, workspace, SimBridge())
    controller.start()
    try:

        def settled_at_first_marker() -> bool:
            controller.set_target(markers[4])  # a target streamed as teleoperation does
            state = controller.state
            return state.at_rest and np.linalg.norm(state.tool_position - markers[4]) < 5e-4
        wait_until(settled_at_first_marker, 15.0, "the arm settled at the first marker",
                   poll_s=0.02)
        reached = ControllerTool(controller, timeout_s=15.0).move_tool_to(markers[0])
        assert np.linalg.norm(reached - markers[0]) < 1e-3
    finally:
        controller.stop()


def test_joint_state_tool_reads_fk_and_the_step_says_when_there_is_no_joint_state(sawyer, server):
    model, config, _ = sawyer
    state = {"q": None}
    tool = JointStateTool(model, lambda: state["q"])
    with pytest.raises(CalibrationError, match="no joint state"):
        tool.tool_position_R()
    step = RobotStep(server, WizardDraft(), tool, default_markers_w(config.workspace.size_m))
    assert not step.gui.move.visible and not step.gui.target_mm.visible
    assert step.record(0) is None
    assert step.message.text == ("Problem: no joint state from the robot yet; check the "
                                 "connection.")
    assert step.move_tool(np.zeros(3)) is None and "jogging" in step.message.text
    state["q"] = model.home_q.copy()
    p = step.record(0)
    np.testing.assert_allclose(p, model.tool_position(model.home_q), atol=1e-12)
    assert "Recorded M1" in step.message.text


def test_dragging_the_gizmo_moves_the_sim_tool_and_snaps_the_gizmo_to_it(sawyer, ik, server):
    model, config, workspace = sawyer
    step = RobotStep(server, WizardDraft(), SimTool(model, ik),
                     default_markers_w(config.workspace.size_m))
    marker = workspace.to_robot(step.markers_w[0])
    for k, phase in enumerate(("start", "update", "end")):
        step._gizmo.position = tuple(marker + (2 - k) * np.array([0.0, 0.0, 0.02]))
        step._gizmo_moved(SimpleNamespace(phase=phase))
    np.testing.assert_allclose(step._tool.tool_position_R(), marker, atol=1e-3)
    np.testing.assert_allclose(step._gizmo.position, step._tool.tool_position_R(), atol=1e-9)
    assert step.gui.tool.content.startswith("Tool at (")


def test_closing_the_wizard_removes_its_gui_and_scene_nodes(sawyer, ik, server, tmp_path):
    model, config, workspace = sawyer
    wizard = CalibrationWizard(
        server, WizardLinks(lambda: None, SimTool(model, ik), get_profile=lambda: None,
                            on_save=None, profile_dir=tmp_path),
        WizardWorkspace(default_markers_w(config.workspace.size_m),
                        T_robot_workspace_shown=workspace.T_robot_workspace))
    nodes = [wizard.robot._tool_node, wizard.robot._gizmo]
    wizard.close()
    for node in nodes:
        with pytest.raises(RuntimeError, match="removed"):
            node.visible = True
    with pytest.raises(RuntimeError, match="removed"):
        wizard.gui.folder.visible = True
    assert not any(p.is_file() for p in tmp_path.iterdir()), "closing must write nothing"
