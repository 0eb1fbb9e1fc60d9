"""CONV_2D and DEPTHWISE_CONV_2D as torch modules (TFLite's asymmetric SAME padding folded
into the kernel where it can be)."""

from __future__ import annotations

import numpy as np
import torch
import torch.nn.functional as F
from torch import nn

from app.perception.tflite_reader import TfliteOp
from app.perception.torch_build import BuildContext, activation_module, spatial_padding


class Conv2d(nn.Module):
    """CONV_2D / DEPTHWISE_CONV_2D: optional asymmetric zero pad, convolution, activation.

    x: (B, C_in, H, W) → (B, C_out, H_out, W_out).
    """

    def __init__(self, conv: nn.Conv2d, pad: tuple[int, int, int, int] | None,
                 activation: nn.Module) -> None:
        super().__init__()
        self.pad = pad
        self.conv = conv
        self.activation = activation

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        if self.pad is not None:
            x = F.pad(x, self.pad)
        return self.activation(self.conv(x))


def _absorb_padding(weight: np.ndarray, before: int, after: int, dilation: int,
                    axis: int) -> tuple[np.ndarray, int] | None:
    """Turn (before, after) zero padding of one axis into a symmetric one, if possible.

    TFLite's SAME padding at stride 2 is ``after = before + 1``. Prepending one zero tap
    to the kernel along ``axis`` (moving the other taps one dilation step later) and
    padding ``after`` on both sides gives the same sums without a padded copy of the
    input. Returns (new weight, symmetric padding) or None when this does not apply.
    """
    if before == after:
        return weight, before
    if after != before + dilation:
        return None
    pad_width = [(0, 0)] * weight.ndim
    pad_width[axis] = (1, 0)
    return np.pad(weight, pad_width), after


def _conv(ctx: BuildContext, op: TfliteOp, weight: np.ndarray, groups: int) -> nn.Module:
    """weight: torch layout (C_out, C_in / groups, kh, kw)."""
    x_shape = ctx.shape(op.inputs[0])
    stride = (op.options.get("stride_h", 1), op.options.get("stride_w", 1))
    dilation = (op.options.get("dilation_h_factor", 1), op.options.get("dilation_w_factor", 1))
    top, bottom, left, right = spatial_padding(ctx, op, (x_shape[1], x_shape[2]),
                                               (weight.shape[2], weight.shape[3]), stride, dilation)
    pad = None
    rows = _absorb_padding(weight, top, bottom, dilation[0], axis=2)
    cols = _absorb_padding(rows[0], left, right, dilation[1], axis=3) if rows else None
    if rows and cols:
        weight, padding = cols[0], (rows[1], cols[1])
    else:
        pad, padding = (left, right, top, bottom), (0, 0)
    c_out, _, kh, kw = weight.shape
    conv = nn.Conv2d(x_shape[3], c_out, (kh, kw), stride=stride, dilation=dilation,
                     groups=groups, padding=padding,
                     bias=len(op.inputs) > 2 and op.inputs[2] >= 0)
    with torch.no_grad():
        conv.weight.copy_(torch.from_numpy(np.ascontiguousarray(weight, dtype=np.float32)))
        if conv.bias is not None:
            conv.bias.copy_(torch.from_numpy(ctx.constant(op.inputs[2]).astype(np.float32)))
    return Conv2d(conv, pad, activation_module(ctx, op))


def build_conv_2d(ctx: BuildContext, op: TfliteOp) -> nn.Module:
    """Filter (C_out, kh, kw, C_in) → torch (C_out, C_in, kh, kw)."""
    weight = ctx.constant(op.inputs[1]).transpose(0, 3, 1, 2)
    groups = ctx.shape(op.inputs[0])[3] // weight.shape[1]
    return _conv(ctx, op, weight, groups)


def build_depthwise_conv_2d(ctx: BuildContext, op: TfliteOp) -> nn.Module:
    """Filter (1, kh, kw, C_in·m) → torch (C_in·m, 1, kh, kw), one group per input channel."""
    weight = ctx.constant(op.inputs[1])[0].transpose(2, 0, 1)[:, None]
    return _conv(ctx, op, weight, ctx.shape(op.inputs[0])[3])
