"""``--bridge mujoco``: the controller's joint commands drive the physics arm's servos; the
fingers follow the gripper state; a physics fault disconnects the bridge and the robot
holds with the reason, until a new episode."""

from __future__ import annotations

import numpy as np
import pytest

from app.physics.bridge import MujocoBridge
from app.physics.world import PhysicsWorld
from app.robot import RobotController, Workspace

pytestmark = pytest.mark.slow  # each builds or runs the physics scene for seconds


@pytest.fixture
def rig(scene, sawyer_model):
    """A controller on the physics bridge, both stepped here on simulated time."""
    bridge = MujocoBridge(PhysicsWorld(scene, sawyer_model.home_q))
    t = [0.0]
    controller = RobotController(sawyer_model, Workspace(sawyer_model.config.workspace),
                                 bridge, clock=lambda: t[0])

    def run(seconds: float, target_R=None) -> None:
        for _ in range(int(round(seconds * 100))):       # the controller's 100 Hz
            if target_R is not None:
                controller.set_target(target_R, now_s=t[0])
            controller.tick(t[0])
            bridge.advance(5)                           # 5 × 2 ms of physics
            t[0] += 0.01

    return bridge, controller, run


def test_the_physics_arm_takes_the_tool_to_a_target_on_w(rig):
    bridge, controller, run = rig
    ws = controller.workspace
    target = ws.to_robot(np.array([0.30, 0.25, 0.12]))   # 12 cm above W, off-centre
    start = bridge.state().tool_R
    run(4.0, target)
    state = bridge.state()
    assert np.linalg.norm(target - start) > 0.1
    assert np.linalg.norm(state.tool_R - target) < 0.005, state.tool_R - target
    # what the controller commanded and what the physics arm did agree
    assert np.max(np.abs(state.arm_q - controller.state.q)) < 0.01
    assert bridge.status().commands_sent > 300 and bridge.status().connected


def test_the_fingers_close_and_open_with_the_gripper_state(rig):
    bridge, _, run = rig
    assert bridge.state().finger_q[0] == pytest.approx(0.0208, abs=1e-3)   # open
    bridge.set_gripper(True)
    run(0.6)
    assert bridge.state().finger_q[0] < -0.010 and bridge.state().gripper_closed
    bridge.set_gripper(False)
    run(0.6)
    assert bridge.state().finger_q[0] > 0.019


def test_an_object_off_the_table_ends_the_episode_and_the_robot_holds(rig):
    bridge, controller, run = rig
    world = bridge.world
    adr = world.scene.object_qpos[1]
    world.data.qpos[adr:adr + 3] = controller.workspace.to_robot(np.array([0.2, 0.2, -0.3]))
    ws = controller.workspace
    run(0.5, ws.to_robot(np.array([0.2, 0.3, 0.12])))
    status = bridge.status()
    assert not status.connected and "green cube fell off the table" in status.error
    assert controller.state.error and "link down" in controller.state.error
    frozen = bridge.state().time_s
    run(0.2)
    assert bridge.state().time_s == frozen                 # no stepping after a fault
    bridge.new_episode(seed=5)
    run(0.1)
    assert bridge.status().connected and bridge.state().fault is None
    assert bridge.state().episode == 1 and bridge.state().seed == 5


def test_a_non_finite_state_is_reported_as_unstable(rig):
    bridge, _, run = rig
    bridge.world.data.qvel[0] = np.nan
    run(0.05)
    assert "unstable" in bridge.status().error


def test_the_worker_keeps_simulated_time_with_the_wall_clock(scene, sawyer_model):
    import time

    bridge = MujocoBridge(PhysicsWorld(scene, sawyer_model.home_q))
    bridge.open()
    try:
        t0, sim0 = time.monotonic(), bridge.state().time_s
        time.sleep(0.5)  # time passing: the wall-clock stretch the simulation keeps to
        wall, sim = time.monotonic() - t0, bridge.state().time_s - sim0
    finally:
        bridge.close()
    assert sim == pytest.approx(wall, abs=0.1 + 0.1 * bridge.lag_skips)


def test_an_object_sunk_into_the_table_is_reported_as_penetration(rig):
    bridge, controller, run = rig
    adr = bridge.world.scene.object_qpos[0]
    p_W = controller.workspace.to_workspace(bridge.world.data.qpos[adr:adr + 3])
    bridge.world.data.qpos[adr:adr + 3] = controller.workspace.to_robot(
        np.array([p_W[0], p_W[1], -0.012]))            # 34.5 mm into the table
    run(0.01)
    assert "penetration" in bridge.status().error and not bridge.status().connected
