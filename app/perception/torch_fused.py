"""Fast CPU execution of a :class:`~app.perception.torch_graph.TfliteModule`.

The module's eager ``forward`` is clear but slow on a small CPU: every convolution is
followed by a separate pass for its activation (memory bound), ``nn.Module`` calls cost
microseconds each, and every intermediate tensor stays alive until the end. This plan
runs the same graph, same results, with:

- oneDNN convolutions (``torch.ops.mkldnn._convolution_pointwise``) on weights reordered
  once into oneDNN's blocked layout, with the fused activation (RELU, RELU6, …) applied
  inside the convolution;
- a convolution whose only reader is an ADD of another tensor fused with that ADD
  (``conv(x) + y`` in one pass, the residual connections of both MediaPipe networks);
- a flat list of plain calls, with each intermediate released after its last reader so
  the allocator reuses warm memory.

Inputs and outputs are those of ``TfliteModule.forward``: x (B, H, W, C) float32 NHWC on
the CPU; returns the graph outputs, each (B, ...). Rank-4 activations are channels-last
NCHW views inside, which is what oneDNN's kernels want.
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Callable
from dataclasses import dataclass

import torch
import torch.nn.functional as F
from torch import nn

from app.errors import ModelError
from app.perception.torch_build import NCHW_TO_NHWC, NHWC_TO_NCHW
from app.perception.torch_conv import Conv2d
from app.perception.torch_graph import TfliteModule
from app.perception.torch_ops import Add


def fused_cpu_available() -> bool:
    """Whether this torch build has oneDNN's fused convolution operator."""
    return torch.backends.mkldnn.is_available() and hasattr(
        torch.ops.mkldnn, "_convolution_pointwise"
    )


def _unary_attr(activation: nn.Module) -> tuple[str, list[float]] | None:
    """oneDNN post-op name and scalars of an activation module; None if it has none."""
    if isinstance(activation, nn.Identity):
        return "none", []
    if isinstance(activation, nn.ReLU):
        return "relu", []
    if isinstance(activation, nn.Hardtanh):  # also ReLU6
        return "hardtanh", [float(activation.min_val), float(activation.max_val)]
    if isinstance(activation, nn.Tanh):
        return "tanh", []
    return None


class _FusedConv:
    """One convolution, optionally + a residual tensor, then the activation, in oneDNN.

    step: the convolution (its own activation is ignored: ``attr`` replaces it).
    attr: oneDNN post-op name and scalars, from :func:`_unary_attr`.
    x: (B, C_in, H, W) float32; residual: (B, C_out, H_out, W_out) or None.
    """

    def __init__(self, step: Conv2d, attr: tuple[str, list[float]]) -> None:
        conv = step.conv
        self.pad = step.pad
        self.padding = list(conv.padding)
        self.stride = list(conv.stride)
        self.dilation = list(conv.dilation)
        self.groups = conv.groups
        self.bias = None if conv.bias is None else conv.bias.detach().float().contiguous()
        self.weight = torch.ops.mkldnn._reorder_convolution_weight(
            conv.weight.detach().float().contiguous(), self.padding, self.stride,
            self.dilation, self.groups, None,
        )
        self.attr, self.scalars = attr

    def __call__(self, x: torch.Tensor, residual: torch.Tensor | None = None) -> torch.Tensor:
        if self.pad is not None:
            x = F.pad(x, self.pad)
        if residual is None:
            return torch.ops.mkldnn._convolution_pointwise(
                x, self.weight, self.bias, self.padding, self.stride, self.dilation,
                self.groups, self.attr, self.scalars, "",
            )
        return torch.ops.mkldnn._convolution_pointwise.binary(
            x, residual, self.weight, self.bias, self.padding, self.stride, self.dilation,
            self.groups, "add", None, None if self.attr == "none" else self.attr,
            self.scalars, None,
        )


@dataclass(frozen=True)
class _Instruction:
    """Call ``fn`` on the tensors ``inputs``, store at ``output``, then drop ``release``."""

    fn: Callable[..., torch.Tensor]
    inputs: tuple[int, ...]
    output: int
    release: tuple[int, ...]


_Planned = tuple[Callable[..., torch.Tensor], tuple[int, ...], int]
"""(function, input tensor indices, output tensor index)."""


def _residual_conv(module: TfliteModule, k: int, readers: Counter,
                   producer: dict[int, int]) -> tuple[int, Conv2d, tuple[str, list[float]]] | None:
    """(step index, convolution, the ADD's oneDNN activation) of the convolution that step
    ``k`` (an ADD) can absorb, or None.

    It must be a convolution without activation whose output only this ADD reads, added
    to a tensor of the same shape (oneDNN's binary post-op does not broadcast).
    """
    step, inputs = module.steps[k], module.step_inputs[k]
    if not isinstance(step, Add) or len(inputs) != 2 or inputs[0] == inputs[1]:
        return None
    attr = _unary_attr(step.activation)
    if attr is None:
        return None
    if module.shapes[inputs[0]] != module.shapes[inputs[1]]:
        return None
    for operand in inputs:
        j = producer.get(operand)
        if j is None or readers[operand] != 1:
            continue
        conv = module.steps[j]
        if isinstance(conv, Conv2d) and isinstance(conv.activation, nn.Identity):
            return j, conv, attr
    return None


def _plan(module: TfliteModule) -> list[_Planned]:
    """One call per step, convolutions in oneDNN, residual convolutions merged into ADDs."""
    readers = Counter(i for inputs in module.step_inputs for i in inputs)
    readers.update(module.output_indices)
    producer = {output: k for k, output in enumerate(module.step_outputs)}
    planned: dict[int, _Planned] = {}
    for k, (step, inputs, output) in enumerate(
            zip(module.steps, module.step_inputs, module.step_outputs)):
        residual = _residual_conv(module, k, readers, producer)
        if residual is not None:
            j, conv, attr = residual
            other = next(i for i in inputs if i != module.step_outputs[j])
            del planned[j]
            planned[k] = (_FusedConv(conv, attr), (module.step_inputs[j][0], other), output)
        elif isinstance(step, Conv2d) and (own := _unary_attr(step.activation)) is not None:
            planned[k] = (_FusedConv(step, own), inputs, output)
        else:
            planned[k] = (step.forward, inputs, output)
    return [planned[k] for k in sorted(planned)]


def _with_releases(plan: list[_Planned], keep: set[int]) -> list[_Instruction]:
    """Instructions that drop each tensor (other than ``keep``) after its last reader."""
    last_read = {i: k for k, (_, inputs, _) in enumerate(plan) for i in inputs}
    return [
        _Instruction(fn, inputs, output, tuple(
            sorted(i for i in set(inputs) if last_read[i] == k and i not in keep)))
        for k, (fn, inputs, output) in enumerate(plan)
    ]


class FusedCpuProgram:
    """A TfliteModule compiled into a flat list of CPU calls (see the module docstring).

    module: the converted graph, float32, on the CPU, in eval mode.
    """

    def __init__(self, module: TfliteModule) -> None:
        if not fused_cpu_available():
            raise RuntimeError("this torch build has no oneDNN fused convolution")
        self.input_hw = module.input_hw
        self._input_index = module.input_index
        self._input_nchw = module.input_nchw
        self._outputs = module.output_indices
        self._output_nchw = module.output_nchw
        self._program = _with_releases(_plan(module), set(self._outputs))
        self._num_tensors = 1 + max(
            [self._input_index, *self._outputs]
            + [i for ins in self._program for i in (*ins.inputs, ins.output)]
        )

    @property
    def num_instructions(self) -> int:
        """Calls per forward pass: the module's steps minus the ADDs merged into convolutions."""
        return len(self._program)

    def __call__(self, x: torch.Tensor) -> tuple[torch.Tensor, ...]:
        values: list[torch.Tensor | None] = [None] * self._num_tensors
        values[self._input_index] = x.permute(NHWC_TO_NCHW) if self._input_nchw else x
        for ins in self._program:
            values[ins.output] = ins.fn(*[values[i] for i in ins.inputs])
            for i in ins.release:
                values[i] = None
        outputs: list[torch.Tensor] = []
        for i, nchw in zip(self._outputs, self._output_nchw):
            value = values[i]
            if value is None:
                raise ModelError(f"the fused program released output tensor {i} before the end")
            outputs.append(value.permute(NCHW_TO_NHWC) if nchw else value)
        return tuple(outputs)
