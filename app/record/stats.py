"""Per-feature statistics as LeRobot keeps them: min, max, mean, std, count, and for the
numeric features the quantiles q01, q10, q50, q90, q99 (LeRobot's ``DEFAULT_QUANTILES``,
keyed ``q{percent:02d}``; its quantile normalisation reads q01 / q99).

Vectors are reduced over frames (one value per element); the camera over frames and
pixels per channel, in RGB order, scaled to [0, 1], shaped (3, 1, 1) (no quantiles: it is
summed as it arrives, not kept). NaN entries (no hand, no target) are left out of the
numbers; an element that is NaN in every frame reads 0.

An episode's quantiles are exact (``numpy.nanquantile``, linear interpolation). Over
several episodes (``stats.json``) they are the count-weighted mean of the episodes'
quantiles, LeRobot 0.4's ``aggregate_feature_stats`` rule: an approximation of the
dataset's quantiles, which are never recomputed from all data. Where either side lacks
them (a dataset recorded before they were written), the merged stats carry none.
"""

from __future__ import annotations

import numpy as np

QUANTILES = {"q01": 0.01, "q10": 0.10, "q50": 0.50, "q90": 0.90, "q99": 0.99}
"""LeRobot's quantile keys and the probabilities they stand for."""


def vector_stats(values: np.ndarray) -> dict[str, np.ndarray]:
    """Stats of (N, ...) ``values`` over axis 0."""
    v = np.asarray(values, dtype=np.float64)
    count = np.sum(np.isfinite(v), axis=0)
    with np.errstate(all="ignore"), _quiet():
        out = {"min": np.nanmin(v, axis=0), "max": np.nanmax(v, axis=0),
               "mean": np.nanmean(v, axis=0), "std": np.nanstd(v, axis=0)}
        quantiles = np.nanquantile(v, list(QUANTILES.values()), axis=0)  # one sort for all
        out.update(zip(QUANTILES, quantiles))
    out = {k: np.nan_to_num(a, nan=0.0) for k, a in out.items()}
    out["count"] = np.array([int(np.max(count)) if count.size else 0])
    return out


def image_stats(sum_rgb: np.ndarray, sumsq_rgb: np.ndarray, lo: np.ndarray, hi: np.ndarray,
                pixels: int, frames: int) -> dict[str, np.ndarray]:
    """Camera stats from running per-channel sums over ``pixels`` values in [0, 1]."""
    mean = sum_rgb / max(pixels, 1)
    std = np.sqrt(np.maximum(sumsq_rgb / max(pixels, 1) - mean**2, 0.0))
    shape = (3, 1, 1)
    return {"min": lo.reshape(shape), "max": hi.reshape(shape), "mean": mean.reshape(shape),
            "std": std.reshape(shape), "count": np.array([frames])}


def merge(a: dict[str, np.ndarray] | None, b: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    """Stats of two disjoint sets of frames together (pooled mean and variance)."""
    if a is None:
        return {k: np.asarray(v) for k, v in b.items()}
    na, nb = float(np.asarray(a["count"]).ravel()[0]), float(np.asarray(b["count"]).ravel()[0])
    n = max(na + nb, 1.0)
    ma, mb = np.asarray(a["mean"], float), np.asarray(b["mean"], float)
    mean = (na * ma + nb * mb) / n
    var = (na * (np.asarray(a["std"], float) ** 2 + (ma - mean) ** 2)
           + nb * (np.asarray(b["std"], float) ** 2 + (mb - mean) ** 2)) / n
    merged = {"min": np.minimum(a["min"], b["min"]), "max": np.maximum(a["max"], b["max"]),
              "mean": mean, "std": np.sqrt(var), "count": np.array([int(na + nb)])}
    for key in QUANTILES:
        if key in a and key in b:
            merged[key] = (na * np.asarray(a[key], float) + nb * np.asarray(b[key], float)) / n
    return merged


def to_json(stats: dict[str, dict[str, np.ndarray]]) -> dict:
    """Nested lists for ``stats.json``."""
    return {key: {s: np.asarray(v).tolist() for s, v in feat.items()}
            for key, feat in stats.items()}


def from_json(data: dict) -> dict[str, dict[str, np.ndarray]]:
    """The inverse of :func:`to_json`."""
    return {key: {s: np.asarray(v) for s, v in feat.items()} for key, feat in data.items()}


class _quiet:
    """Silences numpy's all-NaN-slice warnings (columns with no hand at all)."""

    def __enter__(self):
        import warnings

        self._ctx = warnings.catch_warnings()
        self._ctx.__enter__()
        warnings.simplefilter("ignore", RuntimeWarning)

    def __exit__(self, *exc):
        self._ctx.__exit__(*exc)
