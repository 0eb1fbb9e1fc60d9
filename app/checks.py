"""One declarative range check for the numeric fields of the config dataclasses.

A config's ``__post_init__`` names each field's allowed interval once::

    check_ranges(self, {"port": Bound(0, 65535, integer=True),
                        "ui_rate_hz": Bound(0.0, 30.0, low_open=True, unit="Hz")})

and a value outside it (or NaN, or not a number) raises the project's error naming the
field, the interval and the value given; ``check_value`` checks one value the same way,
and ``finite_matrix`` an array's shape and finiteness. Rules between fields (``min <= max``) stay in the
``__post_init__`` that needs them.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from numbers import Integral, Real

import numpy as np

from app.errors import ConfigError, HandsFreeError, InvalidInputError


@dataclass(frozen=True)
class Bound:
    """The allowed values of one numeric field.

    low, high: the ends of the interval (None: unbounded on that side), in ``unit``.
    low_open, high_open: True where the end itself is not allowed (``> low``, ``< high``).
    integer: the value must be an integer (not a bool).
    finite: inf is refused too (NaN always is).
    optional: None is allowed (the field's "not set").
    unit: shown after the interval, e.g. "s", "Hz", "m".
    symbol: the name the paper or the page uses, shown after the field's ("K_s", "N").
    """

    low: float | None = None
    high: float | None = None
    low_open: bool = False
    high_open: bool = False
    integer: bool = False
    finite: bool = False
    optional: bool = False
    unit: str = ""
    symbol: str = ""

    def allows(self, value: object) -> bool:
        """Whether ``value`` lies in this interval (and is of the right kind)."""
        if value is None:
            return self.optional
        if isinstance(value, bool) or not isinstance(value, Real):
            return False
        if self.integer and not isinstance(value, Integral):
            return False
        v = float(value)
        if math.isnan(v) or (self.finite and math.isinf(v)):
            return False
        if self.low is not None and not (v > self.low if self.low_open else v >= self.low):
            return False
        return self.high is None or (v < self.high if self.high_open else v <= self.high)

    def describe(self) -> str:
        """The rule in words: "in (0, 30] Hz", "an integer >= 1", "a finite number >= 0 s"."""
        kind = "an integer " if self.integer else "a finite number " if self.finite else ""
        if self.low is not None and self.high is not None:
            rule = (f"in {'(' if self.low_open else '['}{_as_text(self.low)}, "
                    f"{_as_text(self.high)}{')' if self.high_open else ']'}")
        elif self.low is not None:
            rule = f"{'>' if self.low_open else '>='} {_as_text(self.low)}"
        elif self.high is not None:
            rule = f"{'<' if self.high_open else '<='} {_as_text(self.high)}"
        else:
            rule = "a number" if not kind else ""
        text = (kind + rule).strip()
        return f"{text} {self.unit}" if self.unit else text


def check_ranges(config: object, bounds: Mapping[str, Bound],
                 error: type[HandsFreeError] = ConfigError) -> None:
    """Raise ``error`` for the first field of ``config`` named in ``bounds`` that is out of
    its bound (:func:`check_value`)."""
    for name, bound in bounds.items():
        check_value(name, getattr(config, name), bound, error)


def check_value(name: str, value: object, bound: Bound,
                error: type[HandsFreeError] = ConfigError) -> None:
    """Raise ``error`` when ``value`` is out of ``bound``: "<name> [(<symbol>)] must be
    <rule>, got <value>; set it within that range"."""
    if bound.allows(value):
        return
    shown = value if isinstance(value, Real) and not isinstance(value, bool) else repr(value)
    label = f"{name} ({bound.symbol})" if bound.symbol else name
    raise error(f"{label} must be {bound.describe()}, got {shown}; set it within that range")


def finite_matrix(name: str, value: object, shape: tuple[int, ...],
                  error: type[HandsFreeError] = InvalidInputError) -> np.ndarray:
    """``value`` as a float64 array of ``shape`` with every entry finite; else ``error``:
    "<name> must be a finite (r, c) matrix, got shape (…)"."""
    array = np.asarray(value, dtype=np.float64)
    if array.shape != shape or not np.all(np.isfinite(array)):
        raise error(f"{name} must be a finite {shape} matrix, got shape {array.shape}")
    return array


def _as_text(x: float) -> str:
    """1.0 → "1", 0.5 → "0.5" (bounds read like the code that sets them)."""
    return f"{x:g}"
