"""Pick-and-place by gesture, step by step: point-and-go lifts every target to the hover
height; a pinch runs a grasp (descend, close, lift) or a release; a FIST or the deadman
stops it and the robot holds; a pinch without the deadman does nothing."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

from app.physics.pick_place import PickPlaceConfig, PickPlacePort
from app.robot import RobotConfig, Workspace
from app.seam.snapshot import IkReport, RobotView


class FakeAdapter:
    """The RobotAdapter's surface: the deadman, the targets it is given and its tool, which
    jumps to each target (a perfect arm)."""

    def __init__(self) -> None:
        ws = Workspace(RobotConfig.named("sawyer").workspace)
        self.controller = SimpleNamespace(workspace=ws,
                                          estop_latch=SimpleNamespace(engaged=False))
        self.enabled = True
        self.tool_R = ws.to_robot(np.array([0.2, 0.3, 0.1]))
        self.targets: list[np.ndarray] = []
        self.holds: list[str] = []

    def set_target(self, p_R, timestamp_s):
        self.targets.append(np.asarray(p_R))
        self.tool_R = np.asarray(p_R)
        return IkReport(q=np.zeros(7), error_m=0.0, reachable=True, clipped=False)

    def hold(self, reason: str) -> None:
        self.holds.append(reason)

    def view(self) -> RobotView:
        return RobotView(tool_R=self.tool_R, target_R=self.targets[-1] if self.targets else None)


class FakeBridge:
    def __init__(self) -> None:
        self.gripper: list[bool] = []

    def set_gripper(self, closed: bool) -> None:
        self.gripper.append(closed)


def _command(**kw):
    base = dict(stop=False, gripper_toggled=False, gripper_closed=False)
    return SimpleNamespace(**{**base, **kw})


@pytest.fixture
def rig():
    clock = [0.0]
    robot, bridge = FakeAdapter(), FakeBridge()
    port = PickPlacePort(robot, bridge, PickPlaceConfig(), clock=lambda: clock[0])
    ws = robot.controller.workspace

    def frames(n: int, point_W=(0.2, 0.3), hand=True):
        for _ in range(n):
            clock[0] += 1 / 30
            if hand:
                port.set_target(ws.to_robot(np.array([*point_W, 0.0])), clock[0])
            else:
                port.hold("no hand")

    return port, robot, bridge, ws, frames


def _z(ws, p_R) -> float:
    return float(ws.to_workspace(p_R)[2])


def test_point_and_go_keeps_the_place_and_lifts_it_to_hover_height(rig):
    port, robot, _, ws, frames = rig
    frames(3, point_W=(0.25, 0.4))
    p_W = ws.to_workspace(robot.targets[-1])
    assert p_W == pytest.approx([0.25, 0.4, 0.12])


def test_a_pinch_runs_descend_close_lift_even_without_a_hand_in_view(rig):
    port, robot, bridge, ws, frames = rig
    frames(3)
    port.on_command(_command(gripper_toggled=True, gripper_closed=True))
    frames(2, hand=False)                                 # the hand left: the action goes on
    assert _z(ws, robot.targets[-1]) == pytest.approx(0.02)          # descending
    frames(3)
    assert bridge.gripper == [True] and port.state().phase == "grasp: closing"
    frames(30)                                            # 1 s: fingers closed, lift
    assert _z(ws, robot.targets[-1]) == pytest.approx(0.12)
    assert port.state().phase == "idle" and not robot.holds
    port.on_command(_command(gripper_toggled=True, gripper_closed=False))   # next: release
    frames(40)
    assert bridge.gripper == [True, False]
    assert min(_z(ws, t) for t in robot.targets[-40:]) == pytest.approx(0.05)


def test_a_fist_stops_the_action_and_the_robot_holds(rig):
    port, robot, bridge, _, frames = rig
    frames(3)
    port.on_command(_command(gripper_toggled=True, gripper_closed=True))
    frames(1)
    port.on_command(_command(stop=True))
    frames(3, hand=False)
    assert robot.holds == ["no hand"] * 3 and bridge.gripper == []
    assert port.state().action is None and "fist" in port.state().phase


def test_the_deadman_released_mid_action_ends_it(rig):
    port, robot, bridge, _, frames = rig
    frames(3)
    port.on_command(_command(gripper_toggled=True, gripper_closed=True))
    robot.enabled = False
    frames(2, hand=False)
    assert robot.holds == ["no hand"] * 2 and port.state().action is None


def test_a_pinch_without_the_deadman_does_nothing(rig):
    port, robot, bridge, _, frames = rig
    robot.enabled = False
    port.on_command(_command(gripper_toggled=True, gripper_closed=True))
    frames(40, hand=False)
    assert bridge.gripper == [] and port.state().action is None


def test_the_hud_shows_the_phase_and_the_physical_gripper():
    from app.seam.snapshot import GestureReport, StateSnapshot
    from app.teleop.session import TeleopSession
    from app.ui.page.hud import Hud

    session = SimpleNamespace(
        physics=SimpleNamespace(state=lambda: SimpleNamespace(arm_q=np.ones(7),
                                                              gripper_closed=True)),
        pick_place=SimpleNamespace(state=lambda: SimpleNamespace(phase="grasp: closing")))
    snap = StateSnapshot(gesture=GestureReport(status="target picked"))
    shown = TeleopSession.physical(session, snap)
    assert shown.robot.q.tolist() == [1.0] * 7 and shown.gesture.gripper_closed
    html = Hud().html(shown, 0.0)
    assert "grasp: closing · target picked" in html and "closed" in html
