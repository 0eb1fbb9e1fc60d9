"""Synthetic hands for the gesture tests."""

from __future__ import annotations

import numpy as np
import pytest

from app.sim.synthetic_hand import make_hand, random_pose
from app.types import Gesture, Hand


@pytest.fixture
def hand_of():
    """``hand_of(gesture, seed=0, **make_hand_kwargs) -> Hand``: a clean synthetic hand,
    palm towards the camera, fingers up, centred in a 640 x 480 image at 0.6 m."""

    def make(gesture: Gesture | str, seed: int = 0, **kwargs) -> Hand:
        rng = np.random.default_rng(seed)
        return make_hand(random_pose(gesture, rng), rng=rng, **kwargs)

    return make
