"""Operator semantics the four MediaPipe graphs do not exercise, on small synthetic graphs.

Each graph is built as a :class:`TfliteGraph` (what the reader returns) and run with batch
2 through both the plain module and the fused CPU plan; the reference is a NumPy
implementation of TFLite's definition, in NHWC.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import torch

from app.perception.tflite_reader import TfliteGraph, TfliteOp, TfliteTensor
from app.perception.torch_fused import FusedCpuProgram
from app.perception.torch_graph import TfliteModule

RELU6 = 3


class _GraphBuilder:
    """Tensors and operators of a synthetic single-input graph (batch 1 shapes)."""

    def __init__(self, input_shape: tuple[int, ...]) -> None:
        self.tensors: list[TfliteTensor] = []
        self.ops: list[TfliteOp] = []
        self.input = self.activation(input_shape)

    def activation(self, shape: tuple[int, ...]) -> int:
        self.tensors.append(TfliteTensor(len(self.tensors), f"t{len(self.tensors)}",
                                         tuple(shape), np.dtype(np.float32)))
        return len(self.tensors) - 1

    def constant(self, data: np.ndarray) -> int:
        data = np.asarray(data)
        self.tensors.append(TfliteTensor(len(self.tensors), f"c{len(self.tensors)}",
                                         data.shape, data.dtype, data))
        return len(self.tensors) - 1

    def op(self, name: str, inputs: list[int], out_shape: tuple[int, ...], **options) -> int:
        out = self.activation(out_shape)
        self.ops.append(TfliteOp(len(self.ops), name, tuple(inputs), (out,), options))
        return out

    def graph(self, outputs: list[int]) -> TfliteGraph:
        return TfliteGraph(Path("synthetic.tflite"), tuple(self.tensors), tuple(self.ops),
                           (self.input,), tuple(outputs))


def _run_both(graph: TfliteGraph, x: np.ndarray) -> list[list[np.ndarray]]:
    module = TfliteModule(graph).eval()
    results = []
    with torch.inference_mode():
        for run in (module, FusedCpuProgram(module)):
            results.append([o.numpy() for o in run(torch.from_numpy(x))])
    return results


def _conv_reference(x: np.ndarray, w: np.ndarray, b: np.ndarray, stride: int,
                    dilation: int, depthwise: bool = False) -> np.ndarray:
    """TFLite SAME convolution, NHWC. w: (C_out, kh, kw, C_in) or (1, kh, kw, C) depthwise."""
    _, h, wd, c = x.shape
    kh, kw = w.shape[1:3]
    out_hw = [-(-s // stride) for s in (h, wd)]
    pads = []
    for size, out, k in zip((h, wd), out_hw, (kh, kw)):
        total = max((out - 1) * stride + (k - 1) * dilation + 1 - size, 0)
        pads.append((total // 2, total - total // 2))
    xp = np.pad(x, ((0, 0), pads[0], pads[1], (0, 0)))
    c_out = w.shape[3] if depthwise else w.shape[0]
    y = np.zeros((x.shape[0], *out_hw, c_out), np.float64)
    for i in range(out_hw[0]):
        for j in range(out_hw[1]):
            for ky in range(kh):
                for kx in range(kw):
                    pixel = xp[:, i * stride + ky * dilation, j * stride + kx * dilation, :]
                    if depthwise:
                        y[:, i, j, :] += pixel * w[0, ky, kx, :]
                    else:
                        y[:, i, j, :] += pixel @ w[:, ky, kx, :].T
    return (y + b).astype(np.float32)


@pytest.mark.parametrize(("size", "stride", "dilation"), [
    (6, 2, 1),  # SAME pads (0, 1): the zero-tap kernel
    (5, 2, 1),  # SAME pads (1, 1)
    (6, 2, 2),  # SAME pads (1, 2) with dilation 2: explicit pad before the convolution
    (5, 1, 2),
])
def test_conv_and_depthwise_same_padding(size: int, stride: int, dilation: int) -> None:
    rng = np.random.default_rng(size * 10 + stride + dilation)
    w = rng.standard_normal((4, 3, 3, 3)).astype(np.float32)
    b = rng.standard_normal(4).astype(np.float32)
    dw = rng.standard_normal((1, 3, 3, 4)).astype(np.float32)
    db = rng.standard_normal(4).astype(np.float32)
    out = -(-size // stride)
    g = _GraphBuilder((1, size, size, 3))
    conv = g.op("CONV_2D", [g.input, g.constant(w), g.constant(b)], (1, out, out, 4),
                padding=0, stride_h=stride, stride_w=stride, dilation_h_factor=dilation,
                dilation_w_factor=dilation, fused_activation_function=RELU6)
    depthwise = g.op("DEPTHWISE_CONV_2D", [conv, g.constant(dw), g.constant(db)],
                     (1, out, out, 4), padding=0, stride_h=1, stride_w=1,
                     dilation_h_factor=dilation, dilation_w_factor=dilation,
                     depth_multiplier=1)
    summed = g.op("ADD", [depthwise, conv], (1, out, out, 4))
    x = rng.standard_normal((2, size, size, 3)).astype(np.float32) * 3
    first = np.clip(_conv_reference(x, w, b, stride, dilation), 0, 6)
    expected = _conv_reference(first, dw, db, 1, dilation, depthwise=True) + first
    for outputs in _run_both(g.graph([summed]), x):
        np.testing.assert_allclose(outputs[0], expected, rtol=1e-4, atol=1e-4)


def test_order_sensitive_ops_follow_nhwc_with_batch() -> None:
    rng = np.random.default_rng(7)
    fc_w = rng.standard_normal((5, 24)).astype(np.float32)
    fc_b = rng.standard_normal(5).astype(np.float32)
    g = _GraphBuilder((1, 2, 3, 4))
    shifted = g.op("ADD", [g.input, g.constant(np.arange(4, dtype=np.float32))], (1, 2, 3, 4))
    flat = g.op("FULLY_CONNECTED", [shifted, g.constant(fc_w), g.constant(fc_b)], (1, 5),
                weights_format=0, keep_num_dims=False)
    rows = g.op("RESHAPE", [shifted, g.constant(np.array([1, 6, 4], np.int32))], (1, 6, 4))
    regrid = g.op("RESHAPE", [shifted, g.constant(np.array([1, 3, 2, 4], np.int32))],
                  (1, 3, 2, 4))
    mean_w = g.op("MEAN", [shifted, g.constant(np.array([2], np.int32))], (1, 2, 4),
                  keep_dims=False)
    mean_hw = g.op("MEAN", [shifted, g.constant(np.array([1, 2], np.int32))], (1, 1, 1, 4),
                   keep_dims=True)
    squashed = g.op("LOGISTIC", [shifted], (1, 2, 3, 4))
    channels = g.op("CONCATENATION", [shifted, squashed], (1, 2, 3, 8), axis=3)
    heights = g.op("CONCATENATION", [shifted, squashed], (1, 4, 3, 4), axis=-3)
    padded = g.op("PAD", [shifted, g.constant(np.array([[0, 0], [1, 0], [0, 2], [1, 1]],
                                                       np.int32))], (1, 3, 5, 6))
    pooled = g.op("MAX_POOL_2D", [g.input], (1, 1, 2, 4), padding=0, stride_h=2,
                  stride_w=2, filter_height=2, filter_width=2)
    outputs = [flat, rows, regrid, mean_w, mean_hw, channels, heights, padded, pooled]
    x = rng.standard_normal((2, 2, 3, 4)).astype(np.float32)
    s = x + np.arange(4, dtype=np.float32)
    sig = 1 / (1 + np.exp(-s))
    x_inf = np.pad(x, ((0, 0), (0, 0), (0, 1), (0, 0)), constant_values=-np.inf)
    expected = [
        s.reshape(2, -1) @ fc_w.T + fc_b,
        s.reshape(2, 6, 4),
        s.reshape(2, 3, 2, 4),
        s.mean(axis=2),
        s.mean(axis=(1, 2), keepdims=True),
        np.concatenate([s, sig], axis=3),
        np.concatenate([s, sig], axis=1),
        np.pad(s, ((0, 0), (1, 0), (0, 2), (1, 1))),
        x_inf.reshape(2, 1, 2, 2, 2, 4).max(axis=(2, 4)),
    ]
    for run in _run_both(g.graph(outputs), x):
        for k, (got, want) in enumerate(zip(run, expected)):
            assert got.shape == want.shape, f"output {k}"
            np.testing.assert_allclose(got, want, rtol=1e-5, atol=1e-5, err_msg=f"output {k}")
