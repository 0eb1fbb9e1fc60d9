"""The scripted operator puts the red cube in the bin with gestures alone, through the real
pipeline (classifier, commander, mapping, pick-and-place, IK, controller, physics), headless,
within 60 s of simulated time."""

from __future__ import annotations

import time

import numpy as np
import pytest

from app.config import AppConfig, SourceConfig
from app.geometry.mapper import HandMapper
from app.geometry.profile import CalibrationProfile
from app.sim.pick_place_operator import PickPlaceOperatorSource
from app.teleop.session import TeleopSession

pytestmark = pytest.mark.slow  # real time: about 20 s of physics


def test_the_scripted_operator_puts_the_cube_in_the_bin_within_60_s(sawyer_meshes):
    holder: dict = {}

    def scene():
        return holder["session"].physics.state()

    def busy() -> bool:
        return holder["session"].pick_place.state().action is not None

    def tool_W() -> np.ndarray:
        s = holder["session"]
        return s.controller.workspace.to_workspace(np.asarray(s.robot.view().tool_R))

    config = AppConfig(bridge="mujoco", source=SourceConfig(spec="demo"))
    mapper = HandMapper(CalibrationProfile.load(config.profile))
    source = PickPlaceOperatorSource(config.source, mapper, scene, busy, tool_W)
    session = holder["session"] = TeleopSession(config, source=source)
    session.new_episode(seed=3)
    session.robot.set_enabled(True)
    session.start()
    phases, grasped_seen = set(), False
    try:
        deadline = time.monotonic() + 240
        while time.monotonic() < deadline:
            state = session.physics.state()
            phases.add(session.pick_place.state().phase)
            grasped_seen |= state.grasped == "red_cube"
            if state.success or state.time_s > 60 or state.fault:
                break
            time.sleep(0.05)
    finally:
        session.stop()
    state = session.physics.state()
    assert state.fault is None, state.fault
    assert state.success, (state.object("red_cube").p_W, state.bin_W, phases)
    assert state.time_s <= 60.0 and source.attempts >= 1
    assert grasped_seen                                   # held by the two fingers' contact
    assert {"grasp: descending", "grasp: closing", "release: opening"} <= phases
