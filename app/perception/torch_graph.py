"""A TFLite graph as one ``torch.nn.Module``, built generically from the flatbuffer.

:class:`TfliteModule` runs the graph's operators in file order, each converted by
:mod:`app.perception.torch_ops`. It takes the graph's single image input in TFLite's
layout and returns the graph outputs in the file's output order:

    x: (B, H, W, C) float32, NHWC, any batch size B (the file is saved with B = 1).
    returns: tuple of tensors, output k with shape (B, *tflite_shape_k[1:]).

Inside, rank-4 activations are NCHW (converted once at the input and back at any rank-4
output), which is what torch's convolution kernels want.
"""

from __future__ import annotations

from pathlib import Path

import torch
from torch import nn

from app.errors import ModelError
from app.perception.tflite_reader import TfliteGraph, read_tflite
from app.perception.torch_build import NCHW_TO_NHWC, NHWC_TO_NCHW, BuildContext
from app.perception.torch_ops import build_op


class TfliteModule(nn.Module):
    """The operators of a :class:`TfliteGraph` as torch modules, wired by tensor index.

    graph: the parsed graph; it must have one input (the image).

    Attributes beside the steps: ``shapes`` (tensor index → TFLite shape, batch 1, NHWC for
    rank 4), ``step_inputs`` / ``step_outputs`` (the tensor indices each step reads and
    writes; constants are inside the steps), ``input_index``, ``output_indices``.
    """

    def __init__(self, graph: TfliteGraph) -> None:
        super().__init__()
        if len(graph.inputs) != 1:
            raise ModelError(
                f"{graph.path.name} has {len(graph.inputs)} inputs; only single-input "
                f"graphs are supported"
            )
        ctx = BuildContext(graph)
        self.source = graph.path.name
        self.input_index = graph.inputs[0]
        self.input_shape = graph.tensors[self.input_index].shape
        self.input_nchw = ctx.is_nchw(self.input_index)
        self.output_indices = tuple(graph.outputs)
        self.output_nchw = tuple(ctx.is_nchw(i) for i in graph.outputs)
        self.shapes = {t.index: t.shape for t in graph.tensors}
        self.steps = nn.ModuleList()
        self.step_inputs: list[tuple[int, ...]] = []
        self.step_outputs: list[int] = []
        available = {self.input_index}
        for op in graph.ops:
            if len(op.outputs) != 1:
                raise ModelError(f"{op.name} (operator #{op.index}) in {graph.path.name} "
                                 f"has {len(op.outputs)} outputs; expected 1")
            inputs = tuple(i for i in op.inputs if i >= 0 and not ctx.is_constant(i))
            missing = [i for i in inputs if i not in available]
            if missing:
                raise ModelError(f"{op.name} (operator #{op.index}) in {graph.path.name} "
                                 f"reads tensors {missing} before they are computed")
            self.steps.append(build_op(ctx, op))
            self.step_inputs.append(inputs)
            self.step_outputs.append(op.outputs[0])
            available.add(op.outputs[0])
        missing = [i for i in self.output_indices if i not in available]
        if missing:
            raise ModelError(f"{graph.path.name}: outputs {missing} are never computed")

    @property
    def input_hw(self) -> tuple[int, int]:
        """(height, width) of the image input in [px]."""
        return int(self.input_shape[1]), int(self.input_shape[2])

    def forward(self, x: torch.Tensor) -> tuple[torch.Tensor, ...]:
        values: dict[int, torch.Tensor] = {
            self.input_index: x.permute(NHWC_TO_NCHW) if self.input_nchw else x
        }
        for step, inputs, output in zip(self.steps, self.step_inputs, self.step_outputs):
            values[output] = step(*[values[i] for i in inputs])
        return tuple(
            values[i].permute(NCHW_TO_NHWC) if nchw else values[i]
            for i, nchw in zip(self.output_indices, self.output_nchw)
        )


def load_tflite_module(path: Path | str) -> TfliteModule:
    """Read ``path`` and convert it; UnsupportedOpError names any unknown op and the file."""
    return TfliteModule(read_tflite(path)).eval()
