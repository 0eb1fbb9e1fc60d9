"""The One Euro filter (Casiez, Roussel, Vogel, CHI 2012) for points of any dimension.

A first-order low-pass filter whose cutoff rises with the speed of the signal: still
points are smoothed hard (low jitter), moving ones lightly (low lag). The speed is the norm
of the low-passed derivative, so the cutoff is the same on every axis and the filtered path
keeps the direction of the motion.
"""

from __future__ import annotations

import math

import numpy as np

from app.errors import InvalidInputError
from app.gestures.config import OneEuroConfig


def smoothing_factor(dt_s: float, cutoff_hz: float) -> float:
    """Exponential smoothing factor α in (0, 1] of a first-order low-pass.

    dt_s: time since the previous sample in [s]; cutoff_hz: cutoff frequency in [Hz].
    """
    tau = 1.0 / (2.0 * math.pi * cutoff_hz)
    return 1.0 / (1.0 + tau / dt_s)


class OneEuroFilter:
    """One Euro filter of a vector signal sampled at irregular times.

    config: cutoffs and speed coefficient (units of the signal per second for ``beta``).
    """

    def __init__(self, config: OneEuroConfig | None = None) -> None:
        self.config = config or OneEuroConfig()
        self.reset()

    def reset(self) -> None:
        """Forget the past; the next sample is passed through unchanged."""
        self._x: np.ndarray | None = None
        self._dx: np.ndarray | None = None
        self._t: float | None = None

    @property
    def value(self) -> np.ndarray | None:
        """The last filtered value, or None before the first sample."""
        return None if self._x is None else self._x.copy()

    def __call__(self, x: np.ndarray, timestamp_s: float) -> np.ndarray:
        """Filter one sample.

        x: (D,) the raw value (e.g. a fingertip in [px]).
        timestamp_s: its time in [s]; must increase from sample to sample.
        Returns: (D,) float64, the filtered value.
        """
        x = np.asarray(x, dtype=np.float64).reshape(-1)
        if not np.all(np.isfinite(x)):
            raise InvalidInputError(f"One Euro filter got a non-finite sample {x}")
        if self._x is None or self._dx is None or self._t is None:
            self._x, self._dx, self._t = x.copy(), np.zeros_like(x), float(timestamp_s)
            return x.copy()
        if x.shape != self._x.shape:
            raise InvalidInputError(f"One Euro filter got shape {x.shape}, was {self._x.shape}")
        dt = float(timestamp_s) - self._t
        if dt <= 0.0:
            raise InvalidInputError(f"timestamps must increase; got a step of {dt} s")
        c = self.config
        a_d = smoothing_factor(dt, c.d_cutoff_hz)
        self._dx = a_d * (x - self._x) / dt + (1.0 - a_d) * self._dx
        cutoff = c.min_cutoff_hz + c.beta * float(np.linalg.norm(self._dx))
        a = smoothing_factor(dt, cutoff)
        self._x = a * x + (1.0 - a) * self._x
        self._t = float(timestamp_s)
        return self._x.copy()
