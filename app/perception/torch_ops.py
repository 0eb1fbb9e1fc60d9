"""TFLite operators as torch modules, and the table that builds them from a graph.

The run-time layout (rank-4 activations NCHW, everything else in TFLite's order) and the
:class:`BuildContext` are in :mod:`app.perception.torch_build`; the convolutions in
:mod:`app.perception.torch_conv`. Operators whose meaning depends on the order (RESHAPE,
CONCATENATION, FULLY_CONNECTED, MEAN, PAD) convert axes or go through NHWC, so results equal
TFLite's for any batch size ``B``.

Each builder takes the :class:`BuildContext` and one
:class:`~app.perception.tflite_reader.TfliteOp` and returns a module whose ``forward``
takes the op's *activation* inputs (constants are folded into the module at build time)
and returns its single output.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import torch
import torch.nn.functional as F
from torch import nn

from app.errors import ModelError
from app.perception.tflite_reader import TfliteOp
from app.perception.torch_build import (
    NCHW_TO_NHWC,
    NHWC_AXIS_IN_NCHW,
    NHWC_TO_NCHW,
    BuildContext,
    activation_module,
    as_layout,
    spatial_padding,
)
from app.perception.torch_conv import build_conv_2d, build_depthwise_conv_2d


class Add(nn.Module):
    """ADD with NumPy broadcasting; ``constant`` (already in the run-time layout) or two inputs."""

    constant: torch.Tensor | None  # a buffer (moves with .to(device))

    def __init__(self, constant: torch.Tensor | None, activation: nn.Module) -> None:
        super().__init__()
        self.register_buffer("constant", constant)
        self.activation = activation

    def forward(self, a: torch.Tensor, b: torch.Tensor | None = None) -> torch.Tensor:
        other = self.constant if b is None else b
        if other is None:
            raise ModelError("ADD has neither a constant operand nor a second input")
        return self.activation(a + other)


def build_add(ctx: BuildContext, op: TfliteOp) -> nn.Module:
    constants = [i for i in op.inputs if ctx.is_constant(i)]
    if len(constants) > 1:
        raise ctx.unsupported(op, "both operands are constants")
    nchw = ctx.is_nchw(op.outputs[0])
    constant = as_layout(ctx.constant(constants[0]), nchw) if constants else None
    return Add(constant, activation_module(ctx, op))


class PRelu(nn.Module):
    """PRELU with one slope per channel. x: (B, C, H, W) or (..., C); slope: (C,)."""

    def __init__(self, slope: torch.Tensor, channel_dim: int) -> None:
        super().__init__()
        self.slope = nn.Parameter(slope, requires_grad=False)
        self.channel_dim = channel_dim

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        if self.channel_dim == 1:
            return F.prelu(x, self.slope)
        return torch.where(x >= 0, x, x * self.slope)


def build_prelu(ctx: BuildContext, op: TfliteOp) -> nn.Module:
    alpha = ctx.constant(op.inputs[1])
    if alpha.ndim and alpha.size != alpha.shape[-1]:
        raise ctx.unsupported(op, f"only per-channel slopes are supported, got {alpha.shape}")
    slope = torch.from_numpy(alpha.reshape(-1).astype(np.float32))
    return PRelu(slope, 1 if ctx.is_nchw(op.inputs[0]) else -1)


class MaxPool2d(nn.Module):
    """MAX_POOL_2D; SAME padding pads with -inf. x: (B, C, H, W) → (B, C, H_out, W_out)."""

    def __init__(self, kernel: tuple[int, int], stride: tuple[int, int],
                 pad: tuple[int, int, int, int], activation: nn.Module) -> None:
        super().__init__()
        self.kernel = kernel
        self.stride = stride
        self.pad = pad if any(pad) else None
        self.activation = activation

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        if self.pad is not None:
            x = F.pad(x, self.pad, value=float("-inf"))
        return self.activation(F.max_pool2d(x, self.kernel, self.stride))


def build_max_pool_2d(ctx: BuildContext, op: TfliteOp) -> nn.Module:
    kernel = (op.options["filter_height"], op.options["filter_width"])
    stride = (op.options["stride_h"], op.options["stride_w"])
    x_shape = ctx.shape(op.inputs[0])
    top, bottom, left, right = spatial_padding(ctx, op, (x_shape[1], x_shape[2]),
                                               kernel, stride)
    return MaxPool2d(kernel, stride, (left, right, top, bottom), activation_module(ctx, op))


class Pad(nn.Module):
    """PAD with zeros; ``pads`` in ``F.pad`` order (last dimension first)."""

    def __init__(self, pads: tuple[int, ...]) -> None:
        super().__init__()
        self.pads = pads

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return F.pad(x, self.pads)


def build_pad(ctx: BuildContext, op: TfliteOp) -> nn.Module:
    paddings = ctx.constant(op.inputs[1]).astype(int).reshape(-1, 2)
    if paddings[0].any():
        raise ctx.unsupported(op, "padding the batch dimension is not supported")
    dims = NHWC_TO_NCHW if ctx.is_nchw(op.inputs[0]) else tuple(range(len(paddings)))
    pads: list[int] = []
    for dim in reversed(dims):
        pads += [int(paddings[dim, 0]), int(paddings[dim, 1])]
    return Pad(tuple(pads))


class ResizeBilinear(nn.Module):
    """RESIZE_BILINEAR to a fixed ``size`` (H, W) in [px]. x: (B, C, H, W)."""

    def __init__(self, size: tuple[int, int], align_corners: bool) -> None:
        super().__init__()
        self.size = size
        self.align_corners = align_corners

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return F.interpolate(x, size=self.size, mode="bilinear",
                             align_corners=self.align_corners)


def build_resize_bilinear(ctx: BuildContext, op: TfliteOp) -> nn.Module:
    align = bool(op.options.get("align_corners", False))
    half_pixel = bool(op.options.get("half_pixel_centers", False))
    if not align and not half_pixel:
        raise ctx.unsupported(
            op, "the legacy sampling (align_corners=False, half_pixel_centers=False) is "
                "not supported; valid: align_corners=True or half_pixel_centers=True"
        )
    size = tuple(int(v) for v in ctx.constant(op.inputs[1]))
    return ResizeBilinear((size[0], size[1]), align)


class Reshape(nn.Module):
    """RESHAPE in TFLite (NHWC) element order, keeping the batch as dim 0.

    shape: the target shape without its batch dimension.
    """

    def __init__(self, shape: tuple[int, ...], from_nchw: bool, to_nchw: bool) -> None:
        super().__init__()
        self.shape = shape
        self.from_nchw = from_nchw
        self.to_nchw = to_nchw

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        if self.from_nchw:
            x = x.permute(NCHW_TO_NHWC)
        x = x.reshape((-1,) + self.shape)
        if self.to_nchw:
            x = x.permute(NHWC_TO_NCHW)
        return x


def build_reshape(ctx: BuildContext, op: TfliteOp) -> nn.Module:
    out_shape = ctx.shape(op.outputs[0])
    return Reshape(tuple(out_shape[1:]), ctx.is_nchw(op.inputs[0]), ctx.is_nchw(op.outputs[0]))


class Concatenation(nn.Module):
    """CONCATENATION along ``dim`` (already in the run-time layout), then activation."""

    def __init__(self, dim: int, activation: nn.Module) -> None:
        super().__init__()
        self.dim = dim
        self.activation = activation

    def forward(self, *xs: torch.Tensor) -> torch.Tensor:
        return self.activation(torch.cat(xs, dim=self.dim))


def build_concatenation(ctx: BuildContext, op: TfliteOp) -> nn.Module:
    if any(ctx.is_constant(i) for i in op.inputs):
        raise ctx.unsupported(op, "constant inputs are not supported")
    rank = len(ctx.shape(op.outputs[0]))
    axis = op.options.get("axis", 0) % rank
    if axis == 0:
        raise ctx.unsupported(op, "concatenating along the batch dimension is not supported")
    dim = NHWC_AXIS_IN_NCHW[axis] if ctx.is_nchw(op.outputs[0]) else axis
    return Concatenation(dim, activation_module(ctx, op))


class Mean(nn.Module):
    """MEAN over ``dims``; a rank-4 input that loses dims is reduced in NHWC order."""

    def __init__(self, dims: tuple[int, ...], keep_dims: bool, to_nhwc: bool) -> None:
        super().__init__()
        self.dims = dims
        self.keep_dims = keep_dims
        self.to_nhwc = to_nhwc

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        if self.to_nhwc:
            x = x.permute(NCHW_TO_NHWC)
        return x.mean(dim=self.dims, keepdim=self.keep_dims)


def build_mean(ctx: BuildContext, op: TfliteOp) -> nn.Module:
    rank = len(ctx.shape(op.inputs[0]))
    axes = tuple(sorted({int(a) % rank for a in np.atleast_1d(ctx.constant(op.inputs[1]))}))
    if 0 in axes:
        raise ctx.unsupported(op, "reducing over the batch dimension is not supported")
    keep = bool(op.options.get("keep_dims", False))
    nchw_in = ctx.is_nchw(op.inputs[0])
    if nchw_in and keep:
        return Mean(tuple(NHWC_AXIS_IN_NCHW[a] for a in axes), True, False)
    return Mean(axes, keep, nchw_in)


class FullyConnected(nn.Module):
    """FULLY_CONNECTED: rows of ``in_features`` (NHWC order) times ``weight`` (out, in)ᵀ.

    out_shape: result shape without the batch dimension.
    """

    def __init__(self, linear: nn.Linear, out_shape: tuple[int, ...], from_nchw: bool,
                 activation: nn.Module) -> None:
        super().__init__()
        self.linear = linear
        self.out_shape = out_shape
        self.from_nchw = from_nchw
        self.activation = activation

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        if self.from_nchw:
            x = x.permute(NCHW_TO_NHWC)
        y = self.linear(x.reshape(-1, self.linear.in_features))
        return self.activation(y.reshape((-1,) + self.out_shape))


def build_fully_connected(ctx: BuildContext, op: TfliteOp) -> nn.Module:
    if op.options.get("weights_format", 0) != 0:
        raise ctx.unsupported(op, "only the DEFAULT weights format is supported")
    weight = ctx.constant(op.inputs[1]).astype(np.float32)
    has_bias = len(op.inputs) > 2 and op.inputs[2] >= 0
    linear = nn.Linear(weight.shape[1], weight.shape[0], bias=has_bias)
    with torch.no_grad():
        linear.weight.copy_(torch.from_numpy(weight))
        if has_bias:
            linear.bias.copy_(torch.from_numpy(ctx.constant(op.inputs[2]).astype(np.float32)))
    out_shape = tuple(ctx.shape(op.outputs[0])[1:])
    return FullyConnected(linear, out_shape, ctx.is_nchw(op.inputs[0]),
                          activation_module(ctx, op))


def build_logistic(ctx: BuildContext, op: TfliteOp) -> nn.Module:
    return nn.Sigmoid()


OP_BUILDERS: dict[str, Callable[[BuildContext, TfliteOp], nn.Module]] = {
    "ADD": build_add,
    "CONCATENATION": build_concatenation,
    "CONV_2D": build_conv_2d,
    "DEPTHWISE_CONV_2D": build_depthwise_conv_2d,
    "FULLY_CONNECTED": build_fully_connected,
    "LOGISTIC": build_logistic,
    "MAX_POOL_2D": build_max_pool_2d,
    "MEAN": build_mean,
    "PAD": build_pad,
    "PRELU": build_prelu,
    "RESHAPE": build_reshape,
    "RESIZE_BILINEAR": build_resize_bilinear,
}
"""Operator name → builder. DEQUANTIZE is folded by the reader and never reaches here."""


def build_op(ctx: BuildContext, op: TfliteOp) -> nn.Module:
    """The torch module of ``op``; UnsupportedOpError naming op and model if unknown."""
    builder = OP_BUILDERS.get(op.name)
    if builder is None:
        raise ctx.unsupported(
            op, "operator not supported by the TFLite→torch converter; supported: "
                + ", ".join(sorted(OP_BUILDERS) + ["DEQUANTIZE (float16 constants)"])
        )
    try:
        return builder(ctx, op)
    except (KeyError, IndexError, ValueError) as exc:
        raise ModelError(
            f"{op.name} (operator #{op.index}) in {ctx.graph.path.name} is malformed: {exc!r}"
        ) from exc
