"""Summary statistics common to the benchmarks."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np


def summarize_ms(samples_s: Sequence[float]) -> dict[str, float]:
    """Median, p95 and count of timings.

    samples_s: durations in [s].
    Returns ``{"median_ms", "p95_ms", "n"}`` with times in [ms].
    """
    arr = np.asarray(samples_s, dtype=np.float64) * 1e3
    if arr.size == 0:
        return {"median_ms": float("nan"), "p95_ms": float("nan"), "n": 0}
    return {
        "median_ms": float(np.median(arr)),
        "p95_ms": float(np.percentile(arr, 95)),
        "n": int(arr.size),
    }


def markdown_table(header: Sequence[str], rows: Sequence[Sequence[object]]) -> str:
    """A GitHub-flavoured Markdown table; floats are printed with 2 decimals."""

    def fmt(v: object) -> str:
        return f"{v:.2f}" if isinstance(v, float) else str(v)

    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(fmt(v) for v in row) + " |" for row in rows]
    return "\n".join(lines)


QUIET_LOAD = 1.5
"""A run whose 1-minute load average reaches this, before or after, is not quiet."""


def load_line(label: str, load: tuple[float, float, float]) -> str:
    """``load`` (``os.getloadavg()``) as one printed line, ``label`` saying when."""
    return f"load average {label}: {load[0]:.2f} {load[1]:.2f} {load[2]:.2f} (1, 5, 15 min)"


def quiet_verdict(before: float, after: float) -> str:
    """The run's label from the 1-minute load average before and after it."""
    worst = max(before, after)
    if worst >= QUIET_LOAD:
        return (f"NOT QUIET: load {worst:.2f} >= {QUIET_LOAD}; these are not the figures, "
                "rerun on a quiet machine")
    return f"quiet: load below {QUIET_LOAD} before and after"
