"""SSD anchors of MediaPipe's palm detector.

The palm model regresses boxes relative to a fixed grid of anchor centres. MediaPipe's
``SsdAnchorsCalculator`` builds them from the options of ``palm_detection_cpu.pbtxt``;
:class:`AnchorConfig` holds those options and :func:`ssd_anchors` reproduces the grid
(fixed anchor size: every anchor is 1×1 in normalised units, only the centres matter).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class AnchorConfig:
    """Options of the anchor grid.

    input_size_px: side of the square model input in [px].
    strides: feature-map stride in [px] of each of the detector's output layers.
    anchor_offset: centre of an anchor inside its cell, in cells (0.5: the cell centre).
    anchors_per_layer: anchors each layer adds per cell (one aspect ratio plus MediaPipe's
        interpolated scale: 2).
    """

    input_size_px: int = 192
    strides: tuple[int, ...] = (8, 16, 16, 16)
    anchor_offset: float = 0.5
    anchors_per_layer: int = 2


def ssd_anchors(config: AnchorConfig = AnchorConfig()) -> np.ndarray:
    """Anchor centres in the order the palm model emits its 2016 predictions.

    Consecutive layers with the same stride share one feature map; for each such map the
    anchors run row by row, cell by cell, and all anchors of one cell are adjacent.
    Returns (N, 2) float32 (x, y) centres normalised to [0, 1] of the model input
    (N = 2016 for the default config: 24·24·2 + 12·12·6).
    """
    centres: list[np.ndarray] = []
    layer = 0
    strides = config.strides
    while layer < len(strides):
        stride = strides[layer]
        same = 0
        while layer < len(strides) and strides[layer] == stride:
            same += 1
            layer += 1
        cells = math.ceil(config.input_size_px / stride)
        ys, xs = np.meshgrid(np.arange(cells), np.arange(cells), indexing="ij")
        grid = np.stack([xs, ys], axis=-1).reshape(-1, 1, 2).astype(np.float64)
        grid = (grid + config.anchor_offset) / cells
        per_cell = same * config.anchors_per_layer
        centres.append(np.repeat(grid, per_cell, axis=1).reshape(-1, 2))
    return np.concatenate(centres, axis=0).astype(np.float32)
