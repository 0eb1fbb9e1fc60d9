"""What every model runner shares: the input batch check and the CPU thread count."""

from __future__ import annotations

import os

import numpy as np

from app.errors import InvalidInputError


def check_batch(batch_nhwc: object, input_hw: tuple[int, int], model: str) -> np.ndarray:
    """Validate a model input batch: (B, H, W, 3) floats with B >= 1 and (H, W) = input_hw.

    model: the model's name, for error messages. Returns the batch as an array.
    """
    batch = np.asarray(batch_nhwc)
    h, w = input_hw
    if batch.ndim != 4 or batch.shape[1:] != (h, w, 3) or batch.shape[0] < 1:
        raise InvalidInputError(
            f"{model} expects a (B, {h}, {w}, 3) batch, got shape {batch.shape}"
        )
    if not np.issubdtype(batch.dtype, np.floating):
        raise InvalidInputError(
            f"{model} expects float RGB values in [0, 1], got dtype {batch.dtype}"
        )
    return batch


def default_threads() -> int:
    """Threads for the CPU runtimes: the cores this process may run on."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # not on Linux
        return os.cpu_count() or 1
