"""What every TFLite → torch operator builder shares: the run-time layout and the graph.

Layout rule (see :mod:`app.perception.torch_graph`): every rank-4 activation is held
**NCHW** (``(B, C, H, W)``, channels at dim 1) so torch's convolutions run on their native
layout; every other tensor keeps TFLite's dimension order. Operators whose meaning depends
on the order convert axes or go through NHWC, so results equal TFLite's for any batch size.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import tflite
import torch
from torch import nn

from app.errors import UnsupportedOpError
from app.perception.tflite_reader import TfliteGraph, TfliteOp

NHWC_TO_NCHW = (0, 3, 1, 2)
NCHW_TO_NHWC = (0, 2, 3, 1)
NHWC_AXIS_IN_NCHW = (0, 2, 3, 1)
"""``NHWC_AXIS_IN_NCHW[a]``: where TFLite's axis ``a`` of a rank-4 tensor lives in NCHW."""

_SAME, _VALID = tflite.Padding.SAME, tflite.Padding.VALID


@dataclass(frozen=True)
class BuildContext:
    """What a builder may ask about the graph.

    graph: the graph being converted.
    """

    graph: TfliteGraph

    def shape(self, index: int) -> tuple[int, ...]:
        """Static TFLite shape (NHWC for rank 4) of tensor ``index``."""
        return self.graph.tensors[index].shape

    def is_constant(self, index: int) -> bool:
        return index >= 0 and self.graph.tensors[index].is_constant

    def constant(self, index: int) -> np.ndarray:
        return self.graph.constant(index)

    def is_nchw(self, index: int) -> bool:
        """Whether tensor ``index`` is held NCHW at run time (rank-4 activations)."""
        return len(self.shape(index)) == 4 and not self.is_constant(index)

    def unsupported(self, op: TfliteOp, detail: str) -> UnsupportedOpError:
        """The error for an operator (or an option of one) the converter cannot run."""
        return UnsupportedOpError(
            f"{op.name} (operator #{op.index}) in {self.graph.path.name}: {detail}"
        )


def activation_module(ctx: BuildContext, op: TfliteOp) -> nn.Module:
    """The op's fused activation (``fused_activation_function`` option) as a module.

    In place where torch allows it: it always runs on the op's freshly computed result.
    """
    code = op.options.get("fused_activation_function", 0)
    modules: dict[int, Callable[[], nn.Module]] = {
        0: nn.Identity,
        1: lambda: nn.ReLU(inplace=True),
        2: lambda: nn.Hardtanh(-1.0, 1.0, inplace=True),
        3: lambda: nn.ReLU6(inplace=True),
        4: nn.Tanh,
    }
    if code not in modules:
        names = {v: k for k, v in vars(tflite.ActivationFunctionType).items()
                 if not k.startswith("_")}
        raise ctx.unsupported(
            op, f"fused activation {names.get(code, code)} is not supported; valid choices: "
                + ", ".join(names[c] for c in modules)
        )
    return modules[code]()


def same_padding(size: int, kernel: int, stride: int, dilation: int) -> tuple[int, int]:
    """TFLite SAME padding of one spatial dimension: (before, after) in [px].

    The extra pixel of an odd total goes after (bottom/right), as TFLite pads.
    """
    out = -(-size // stride)
    effective = (kernel - 1) * dilation + 1
    total = max((out - 1) * stride + effective - size, 0)
    return total // 2, total - total // 2


def spatial_padding(ctx: BuildContext, op: TfliteOp, hw: tuple[int, int],
                    kernel: tuple[int, int], stride: tuple[int, int],
                    dilation: tuple[int, int] = (1, 1)) -> tuple[int, int, int, int]:
    """(top, bottom, left, right) padding in [px] for the op's ``padding`` option."""
    padding = op.options.get("padding", _SAME)
    if padding == _VALID:
        return 0, 0, 0, 0
    if padding != _SAME:
        raise ctx.unsupported(op, f"padding {padding} is not supported; valid: SAME, VALID")
    top, bottom = same_padding(hw[0], kernel[0], stride[0], dilation[0])
    left, right = same_padding(hw[1], kernel[1], stride[1], dilation[1])
    return top, bottom, left, right


def as_layout(array: np.ndarray, nchw: bool) -> torch.Tensor:
    """A constant operand of an elementwise op, broadcastable in the run-time layout."""
    array = np.asarray(array, dtype=np.float32)
    if nchw:
        array = array.reshape((1,) * (4 - array.ndim) + array.shape).transpose(NHWC_TO_NCHW)
    return torch.from_numpy(np.ascontiguousarray(array))
