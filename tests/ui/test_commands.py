"""The operator's commands (page and ``POST /api/command``): a value out of range is refused
with its field, its symbol and its range, and nothing of that request is applied."""

from __future__ import annotations

import math

import pytest

from app.errors import InvalidInputError
from app.teleop.rules import apply_to
from app.ui.commands import commands_from_json


def apply_command(controls, body):
    return apply_to(controls, commands_from_json(body))


class Controls:
    """Records what a command changed."""

    def __init__(self) -> None:
        self.calls: list[tuple] = []

    def set_mode(self, mode): self.calls.append(("mode", mode))
    def set_frames_to_pick(self, n): self.calls.append(("frames_to_pick", n))
    def set_scale(self, k): self.calls.append(("scale", k))
    def set_enabled(self, on): self.calls.append(("enable", on))
    def estop(self, by="an operator"): self.calls.append(("estop",))
    def reset(self): self.calls.append(("reset",))
    def home(self): self.calls.append(("home",))
    def settings(self): return {"calls": list(self.calls), "estop": False}


@pytest.mark.parametrize("body,message", [
    ({"frames_to_pick": 0}, "frames_to_pick (N) must be an integer in [1, 60], got 0"),
    ({"frames_to_pick": 61}, "frames_to_pick (N) must be an integer in [1, 60], got 61"),
    ({"frames_to_pick": 7.0}, "frames_to_pick (N) must be an integer in [1, 60], got 7.0"),
    ({"frames_to_pick": True}, "frames_to_pick (N) must be an integer in [1, 60], got True"),
    ({"scale": 0.01}, "scale (K_s) must be a finite number in [0.05, 20], got 0.01"),
    ({"scale": math.nan}, "scale (K_s) must be a finite number in [0.05, 20], got nan"),
    ({"scale": "2"}, "scale (K_s) must be a finite number in [0.05, 20], got '2'"),
])
def test_an_out_of_range_value_is_refused_and_nothing_is_applied(body, message) -> None:
    controls = Controls()
    with pytest.raises(InvalidInputError) as err:
        apply_command(controls, {"enable": True, "mode": "continuous", **body})
    assert str(err.value).startswith(message)
    assert controls.calls == []


def test_values_in_range_are_applied() -> None:
    controls = Controls()
    settings = apply_command(controls, {"frames_to_pick": 60, "scale": 0.05})
    assert settings["calls"] == [("frames_to_pick", 60), ("scale", 0.05)]
