"""The scripted operator (the demo source with ``--bridge mujoco``) puts the red cube in the
bin with gestures alone, through the real pipeline (classifier, commander, mapping,
pick-and-place, IK, controller, physics), headless, within 60 s of simulated time."""

from __future__ import annotations

import pytest
from conftest import wait_until

from app.config import AppConfig, SourceConfig
from app.physics.scripted_operator import PickPlaceOperatorSource
from app.teleop.session import TeleopSession

pytestmark = pytest.mark.slow  # real time: about 20 s of physics


def test_the_scripted_operator_puts_the_cube_in_the_bin_within_60_s(sawyer_meshes):
    session = TeleopSession(AppConfig(bridge="mujoco", source=SourceConfig(spec="demo")))
    source = session.pipeline.source
    assert isinstance(source, PickPlaceOperatorSource)
    session.new_episode(seed=3)
    session.robot.set_enabled(True)                      # the deadman, as a viewer would
    session.start()
    phases, grasped, seen = set(), [], []

    def over() -> bool:
        seen.append(state := session.physics.state())
        phases.add(session.pick_place.state().phase)
        grasped.append(state.grasped == "red_cube")
        return state.success or state.time_s > 60 or state.fault is not None
    try:
        wait_until(over, 240.0, "the episode's end (success, fault or 60 s simulated)")
    finally:
        session.stop()
    state = seen[-1]  # the state that ended it: the arm moves on while the session stops
    assert state.fault is None and session.physics.state().fault is None, state.fault
    assert state.success, (state.object("red_cube").p_W, state.bin_W, phases)
    assert state.time_s <= 60.0 and source.attempts >= 1 and state.seed == 3
    assert any(grasped)                                   # held by the two fingers' contact
    assert {"grasp: descending", "grasp: closing", "release: opening"} <= phases
