"""app.checks: a config value outside its declared bound is refused with a message that
names the field, the rule and the value."""

import numpy as np
import pytest

from app.checks import Bound, check_ranges, check_value, finite_matrix
from app.config import PipelineConfig, ServerConfig, SourceConfig
from app.errors import ConfigError, InvalidInputError
from app.robot import SafetyConfig


@pytest.mark.parametrize("make, text", [
    (lambda: ServerConfig(port=70000), "port must be an integer in [0, 65535], got 70000"),
    (lambda: ServerConfig(port=80.5), "port must be an integer in [0, 65535], got 80.5"),
    (lambda: ServerConfig(ui_rate_hz=0.0), "ui_rate_hz must be in (0, 30] Hz, got 0.0"),
    (lambda: ServerConfig(ui_rate_hz=float("nan")), "ui_rate_hz must be in (0, 30] Hz, got nan"),
    (lambda: SourceConfig(width=16), "width must be >= 32 px, got 16"),
    (lambda: PipelineConfig(frame_wait_s=0.0), "frame_wait_s must be > 0 s, got 0.0"),
    (lambda: PipelineConfig(restart_backoff_s="1"), "restart_backoff_s must be >= 0 s, got '1'"),
])
def test_out_of_range_config_names_field_rule_and_value(make, text):
    with pytest.raises(ConfigError) as refused:
        make()
    assert str(refused.value).startswith(text)
    assert "set it within that range" in str(refused.value)


def test_a_symbol_follows_the_field_and_one_value_is_checked_the_same_way():
    with pytest.raises(ConfigError, match=r"^n \(N\) must be an integer >= 1, got 0; set it"):
        check_value("n", 0, Bound(1, integer=True, symbol="N"))
    check_value("n", 3, Bound(1, integer=True, symbol="N"))


def test_in_range_values_of_numpy_types_and_optional_none_pass():
    ServerConfig(port=np.int64(8080), api_port=None, ui_rate_hz=np.float64(30.0))
    PipelineConfig(restart_backoff_s=0.0)


def test_the_error_class_is_the_callers():
    with pytest.raises(InvalidInputError, match="watchdog_timeout_s must be a finite number"):
        SafetyConfig(watchdog_timeout_s=float("inf"))


@pytest.mark.parametrize("bound, value, ok", [
    (Bound(0.0, 1.0, high_open=True), 1.0, False), (Bound(0.0, 1.0, high_open=True), 0.0, True),
    (Bound(high=2.0), -1e9, True), (Bound(high=2.0), 2.5, False),
    (Bound(1, integer=True), True, False), (Bound(), float("inf"), True),
    (Bound(finite=True), float("inf"), False), (Bound(), None, False),
])
def test_bound_edges(bound, value, ok):
    class Cfg:
        x = value
    if ok:
        check_ranges(Cfg(), {"x": bound})
    else:
        with pytest.raises(ConfigError, match="^x must be"):
            check_ranges(Cfg(), {"x": bound})


@pytest.mark.parametrize("value", [np.zeros((3, 2)), [[1.0, np.nan], [0.0, 1.0]], [1.0, 2.0]])
def test_finite_matrix_refuses_other_shapes_and_non_finite_entries(value):
    with pytest.raises(InvalidInputError, match=r"^A must be a finite \(2, 2\) matrix, got shape"):
        finite_matrix("A", value, (2, 2))
    assert finite_matrix("A", [[1, 2], [3, 4]], (2, 2)).dtype == np.float64
