"""The real Sawyer on the page: Rethink's meshes and gripper in headless Chromium, against
the simple shapes drawn when they are not fetched; the fingers follow the gripper state."""

from __future__ import annotations

import time
from dataclasses import replace

import cv2
import numpy as np
import pytest
import viser
from apphelpers import make_app
from conftest import free_port, new_page

from app.config import SourceConfig
from app.robot import RobotConfig, RobotModel
from app.robot.display import load_display_robot
from app.seam.snapshot import GestureReport, RobotView, StateSnapshot
from app.sources import PushSource
from app.ui.page.scene import SceneGeometry, SceneView

FINGER_NODES = ("right_gripper_l_finger", "right_gripper_r_finger_tip", "right_gripper_base")


def _idle_app():
    """The app with a source that sends nothing: the robot rests at home."""
    return make_app(source=PushSource(SourceConfig(spec="browser")))


def _screenshot(browser, url: str) -> np.ndarray:
    page = new_page(browser, viewport={"width": 1200, "height": 800})
    try:
        page.goto(url)
        page.get_by_text("robot:", exact=False).first.wait_for(timeout=30000)
        # the 3-D view (not the side panel), once two shots 1 s apart agree: every mesh
        # streamed and drawn, however busy the machine
        previous, deadline = None, time.monotonic() + 30.0
        while True:
            time.sleep(1.0)  # time passing: the view holds still for 1 s
            image = cv2.imdecode(np.frombuffer(page.screenshot(), np.uint8),
                                 cv2.IMREAD_COLOR)[:, :-420].astype(int)
            if previous is not None:
                moved = (np.abs(image - previous).max(axis=2) > 30).mean()
                if moved < 0.0005 or time.monotonic() > deadline:
                    return image
            previous = image
    finally:
        page.close()


def _mesh_names(app) -> list[str]:
    return [mesh.name for mesh in app.scene.handles.urdf._meshes]


@pytest.mark.browser
@pytest.mark.slow
def test_the_page_draws_rethinks_sawyer_and_gripper_not_the_simple_shapes(
        sawyer_meshes, model_paths, browser, tmp_path, monkeypatch):
    real = _idle_app()
    try:
        names = _mesh_names(real)
        for node in FINGER_NODES + ("right_l4", "pedestal"):
            assert any(node in name for name in names), node
        assert real.robot_note.content.startswith("robot: Rethink's sawyer meshes")
        shot_real = _screenshot(browser, real.url)
    finally:
        real.stop()

    monkeypatch.setenv("HANDSFREE_MODEL_DIR", str(next(iter(model_paths.values())).parent))
    monkeypatch.setenv("HANDSFREE_CACHE_DIR", str(tmp_path))
    monkeypatch.setenv("ROS_PACKAGE_PATH", "")
    simple = _idle_app()
    try:
        assert "handsfree robots fetch sawyer" in simple.robot_note.content
        assert any("right_gripper_l_finger" in name for name in _mesh_names(simple))
        shot_simple = _screenshot(browser, simple.url)
    finally:
        simple.stop()
    cv2.imwrite("/tmp/handsfree_sawyer_meshes.png", shot_real.astype(np.uint8))
    cv2.imwrite("/tmp/handsfree_sawyer_shapes.png", shot_simple.astype(np.uint8))
    assert shot_real.std() > 10 and shot_simple.std() > 10, "a 3-D view is blank"
    differs = np.abs(shot_real - shot_simple).max(axis=2) > 30
    assert differs.mean() > 0.01, f"only {differs.mean():.4f} of the view differs"


@pytest.mark.slow
def test_the_fingers_follow_the_gripper_state(sawyer_meshes):
    model = RobotModel(RobotConfig.named("sawyer"))
    server = viser.ViserServer(host="127.0.0.1", port=free_port(), verbose=False)
    try:
        scene = SceneView(server, load_display_robot(model),
                          SceneGeometry(workspace_corners_R=np.zeros((4, 3))))
        urdf = scene.handles.urdf
        frames = dict(zip([j.child for j in urdf._joint_map_values], urdf._joint_frames))
        snap = StateSnapshot(robot=RobotView(q=model.home_q, tool_R=np.zeros(3)))

        def finger_y(closed: bool) -> float:
            scene.update(replace(snap, gesture=GestureReport(gripper_closed=closed)))
            return float(frames["right_gripper_l_finger"].position[1])

        opened, closed, reopened = finger_y(False), finger_y(True), finger_y(False)
        assert opened == pytest.approx(0.01 + 0.020833) and reopened == opened
        assert closed == pytest.approx(0.01 - 0.0115)
    finally:
        server.stop()
