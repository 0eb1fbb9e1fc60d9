"""One Euro filter of a fingertip at 30 fps: ≥ 5x less jitter when still, ≤ 2 frames lag.

Noise: 2 px per axis (the order of a landmark model's jitter on a 640 x 480 image). Lag of a
step: frames from the step until the output has covered half of it (the step response's
delay), for steps of 20 σ and more (a deliberate move of the fingertip, ≥ 40 px).
"""

from __future__ import annotations

import numpy as np
import pytest

from app.errors import InvalidInputError
from app.gestures import OneEuroFilter

FPS = 30.0
SIGMA_PX = 2.0


def filtered(raw: np.ndarray) -> np.ndarray:
    f = OneEuroFilter()
    return np.array([f(x, i / FPS) for i, x in enumerate(raw)])


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_still_fingertip_jitter_is_cut_at_least_five_times(seed):
    rng = np.random.default_rng(seed)
    raw = np.array([320.0, 240.0]) + rng.normal(0.0, SIGMA_PX, (900, 2))
    out = filtered(raw)[60:]  # after the first two seconds; 28 s of a still hand
    ratio = raw[60:].std(axis=0) / out.std(axis=0)
    assert np.all(ratio >= 5.0), ratio
    assert np.linalg.norm(out.mean(axis=0) - [320.0, 240.0]) < 1.0  # no bias


@pytest.mark.parametrize("step_px", [40.0, 80.0, 160.0])
def test_a_step_lags_at_most_two_frames(step_px):
    rng = np.random.default_rng(5)
    clean = np.zeros((90, 2))
    clean[45:] = (step_px, -0.5 * step_px)
    out = filtered(clean + rng.normal(0.0, SIGMA_PX, clean.shape))
    covered = (out[45:] @ clean[-1]) / (clean[-1] @ clean[-1])
    half = int(np.argmax(covered >= 0.5))
    assert covered[half] >= 0.5 and half <= 2, covered[:6]
    # and it settles: within 10 % of the step a few frames later
    assert np.all(covered[10:] > 0.9), covered[:12]


def test_irregular_timestamps_and_bad_samples():
    f = OneEuroFilter()
    np.testing.assert_allclose(f(np.array([1.0, 2.0]), 0.0), [1.0, 2.0])
    f(np.array([1.5, 2.0]), 0.013)
    f(np.array([1.5, 2.0]), 0.101)
    with pytest.raises(InvalidInputError, match="increase"):
        f(np.array([1.0, 2.0]), 0.101)
    with pytest.raises(InvalidInputError, match="non-finite"):
        f(np.array([np.nan, 2.0]), 0.2)
    with pytest.raises(InvalidInputError, match="shape"):
        f(np.array([1.0, 2.0, 3.0]), 0.2)
