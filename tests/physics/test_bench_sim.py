"""``handsfree bench sim``'s parts: each is measured on the real scene (counts and positive
times; the figures themselves go in the README, as measured)."""

from __future__ import annotations

import pytest

from app.bench.sim import time_parts

pytestmark = pytest.mark.slow  # builds the scene and runs the IK


def test_the_parts_are_measured_on_the_real_scene(sawyer_meshes):
    parts = time_parts(steps=50, ticks=20, renders=2)
    assert parts["step"]["n"] == 50 and parts["step"]["median_ms"] > 0
    assert parts["tick"]["n"] == 20 and parts["tick"]["median_ms"] > 0
    assert parts["render"]["n"] == (0 if parts["camera_note"] else 2)
