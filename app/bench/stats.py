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
