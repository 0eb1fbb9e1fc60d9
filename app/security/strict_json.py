"""Strict JSON for every API answer: what ``JSON.parse`` and any strict parser accept.

Python's ``json.dumps`` writes ``NaN`` and ``Infinity`` for non-finite floats (e.g. an IK
error [m] without a target), which is not JSON: a browser's ``JSON.parse`` throws on the
whole answer. :func:`dumps` writes every non-finite number as ``null`` (the value is
unknown) and numpy scalars as plain numbers, and refuses anything else that JSON cannot
hold (``allow_nan=False`` stays on as the last check).
"""

from __future__ import annotations

import json
import math
from typing import Any

import numpy as np


def finite_or_none(value: Any) -> Any:
    """``value`` with every non-finite float inside it (dicts, lists, tuples, numpy
    scalars and arrays) replaced by None."""
    if isinstance(value, bool) or value is None or isinstance(value, str):
        return value
    if isinstance(value, (float, np.floating)):
        return float(value) if math.isfinite(value) else None
    if isinstance(value, np.integer):
        return int(value)
    if isinstance(value, np.ndarray):
        return finite_or_none(value.tolist())
    if isinstance(value, dict):
        return {k: finite_or_none(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [finite_or_none(v) for v in value]
    return value


def dumps(value: Any) -> str:
    """``value`` as strict JSON (non-finite numbers as null)."""
    return json.dumps(finite_or_none(value), allow_nan=False)
