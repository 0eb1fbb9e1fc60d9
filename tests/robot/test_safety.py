"""The safety stage: clipping to W, refusing bad targets, watchdog and latched e-stop."""

from __future__ import annotations

import numpy as np
import pytest

from app.errors import InvalidInputError, SafetyError
from app.robot import EStop, SafetyStage, Watchdog


def test_targets_are_clipped_into_w_plus_margin(workspace):
    stage = SafetyStage(workspace)
    inside = workspace.to_robot([0.2, 0.3, 0.05])
    ok = stage.check(inside)
    assert not ok.clipped and np.allclose(ok.position, inside)
    m = workspace.config.margin_m
    w, h = workspace.size_m
    lo, hi = workspace.config.normal_range_m
    cases = {
        (-0.3, 0.3, 0.0): (-m, 0.3, 0.0),            # far left of the pane
        (0.2, 5.0, 0.0): (0.2, h + m, 0.0),          # far above
        (0.2, 0.3, -0.1): (0.2, 0.3, lo),            # behind the pane: never through it
        (w + 1, -1, 9): (w + m, -m, hi),              # out on every axis
        (w + m / 2, 0.3, 0.0): (w + m / 2, 0.3, 0.0),  # within the margin: untouched
        (0.2, 0.3, -2e-6): (0.2, 0.3, lo),           # on a calibrated pane microns below
    }
    for asked, expected in cases.items():
        out = stage.check(workspace.to_robot(asked))
        assert np.allclose(workspace.to_workspace(out.position), expected, atol=1e-12)
        # moved into the box always; reported clipped only beyond a calibration's error
        assert out.clipped == (asked != expected and asked[2] != -2e-6)
        assert np.allclose(out.requested, workspace.to_robot(asked))


@pytest.mark.parametrize("bad", [[np.nan, 0, 0], [0, 0, np.inf], [0, -np.inf, 0],
                                 [1.0, 2.0], [[1, 2, 3]], "x", None])
def test_non_finite_or_malformed_targets_are_refused(workspace, bad):
    with pytest.raises(SafetyError):
        SafetyStage(workspace).check(bad)


def test_watchdog_goes_stale_after_its_timeout():
    dog = Watchdog(0.2)
    assert dog.stale(0.0)                            # never fed: stale
    dog.feed(10.0)
    assert not dog.stale(10.0) and not dog.stale(10.2)
    assert dog.stale(10.2001)
    assert dog.age(10.15) == pytest.approx(0.15)
    dog.clear()
    assert dog.stale(10.0)
    with pytest.raises(InvalidInputError):
        Watchdog(0.0)


def test_estop_latches_until_reset():
    stop = EStop()
    assert not stop.engaged
    stop.trip("operator")
    stop.trip("second")
    assert stop.engaged and stop.reason == "operator"
    assert stop.engaged                              # still latched, nothing released it
    stop.reset()
    assert not stop.engaged and stop.reason is None


@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf, None, "now"])
def test_watchdog_refuses_a_time_that_would_never_go_stale(bad):
    dog = Watchdog(0.2)
    with pytest.raises(InvalidInputError, match="finite"):
        dog.feed(bad)                                # NaN or inf: age 0 for ever
    assert dog.stale(0.0)
