"""Read a TFLite flatbuffer into plain Python: tensors, operators, options, constants.

The ``tflite`` package gives object-per-field access to the flatbuffer; this module turns
the first subgraph into a :class:`TfliteGraph` of dataclasses that the torch converter
(:mod:`app.perception.torch_graph`) walks without touching flatbuffer objects.

Shapes are the graph's static shapes, TFLite layout (activations NHWC, ``CONV_2D``
filters ``(out, kh, kw, in)``, ``DEPTHWISE_CONV_2D`` filters ``(1, kh, kw, out)``).

``DEQUANTIZE`` of a float16 constant (how MediaPipe stores its weights) is folded here:
its output becomes a float32 constant and the operator disappears from ``ops``.
"""

from __future__ import annotations

import inspect
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import tflite
from tflite.utils import BUILTIN_OPCODE2NAME

from app.errors import ModelError, UnsupportedOpError

_NUMPY_DTYPES: dict[int, np.dtype] = {
    tflite.TensorType.FLOAT32: np.dtype(np.float32),
    tflite.TensorType.FLOAT16: np.dtype(np.float16),
    tflite.TensorType.FLOAT64: np.dtype(np.float64),
    tflite.TensorType.INT8: np.dtype(np.int8),
    tflite.TensorType.UINT8: np.dtype(np.uint8),
    tflite.TensorType.INT16: np.dtype(np.int16),
    tflite.TensorType.INT32: np.dtype(np.int32),
    tflite.TensorType.INT64: np.dtype(np.int64),
    tflite.TensorType.BOOL: np.dtype(np.bool_),
}

_OPTIONS_CLASS_NAMES = {
    value: name for name, value in vars(tflite.BuiltinOptions).items()
    if not name.startswith("_") and isinstance(value, int)
}

_SKIPPED_OPTION_METHODS = ("GetRootAs", "Init")
_SKIPPED_OPTION_SUFFIXES = ("BufferHasIdentifier", "Length", "IsNone")


@dataclass(frozen=True)
class TfliteTensor:
    """One tensor of the graph.

    index: position in the subgraph's tensor table.
    name: the tensor's name in the file.
    shape: static shape, TFLite layout (activations NHWC, batch first).
    dtype: element type of the tensor.
    data: the constant's values, shape ``shape``, or None for an activation.
    """

    index: int
    name: str
    shape: tuple[int, ...]
    dtype: np.dtype
    data: np.ndarray | None = None

    @property
    def is_constant(self) -> bool:
        return self.data is not None


@dataclass(frozen=True)
class TfliteOp:
    """One operator of the graph.

    index: position in the subgraph's operator list (as in the file, DEQUANTIZE included).
    name: builtin operator name as TFLite spells it (``"CONV_2D"``), or the custom code of
        a custom operator.
    inputs: tensor indices; -1 marks an omitted optional input.
    outputs: tensor indices.
    options: builtin options in snake_case (``{"stride_h": 2, "padding": 0, …}``),
        with enum fields as their integer values.
    """

    index: int
    name: str
    inputs: tuple[int, ...]
    outputs: tuple[int, ...]
    options: dict[str, Any] = field(default_factory=dict)


@dataclass(frozen=True)
class TfliteGraph:
    """The first subgraph of a ``.tflite`` file.

    path: the file it was read from (for error messages).
    tensors: every tensor, by index.
    ops: operators in execution order, folded DEQUANTIZE removed.
    inputs: indices of the graph inputs.
    outputs: indices of the graph outputs, in the file's output order.
    """

    path: Path
    tensors: tuple[TfliteTensor, ...]
    ops: tuple[TfliteOp, ...]
    inputs: tuple[int, ...]
    outputs: tuple[int, ...]

    def tensor(self, index: int) -> TfliteTensor:
        return self.tensors[index]

    def constant(self, index: int) -> np.ndarray:
        """The values of constant tensor ``index``; ModelError if it is an activation."""
        data = self.tensors[index].data
        if data is None:
            raise ModelError(
                f"{self.path.name}: tensor {index} ({self.tensors[index].name}) is expected "
                f"to be a constant but is computed at run time"
            )
        return data

    def op_names(self) -> list[str]:
        """Names of the operators still in the graph, in order (DEQUANTIZE folded away)."""
        return [op.name for op in self.ops]


def _snake_case(name: str) -> str:
    """``"DilationHFactor"`` → ``"dilation_h_factor"``."""
    name = re.sub(r"([A-Z]+)([A-Z][a-z])", r"\1_\2", name)
    return re.sub(r"([a-z0-9])([A-Z])", r"\1_\2", name).lower()


def _read_options(op: tflite.Operator) -> dict[str, Any]:
    """Every scalar or vector field of an operator's builtin options, generically.

    Only ``builtin_options`` is read; the ``builtin_options_2`` table of operators added
    after TFLite ran out of union slots is not (none of the MediaPipe graphs has one).
    """
    options_type = op.BuiltinOptionsType()
    table = op.BuiltinOptions()
    if options_type == 0 or table is None:
        return {}
    class_name = _OPTIONS_CLASS_NAMES.get(options_type)
    options_class = getattr(tflite, class_name, None) if class_name else None
    if options_class is None:
        return {}
    options = options_class()
    options.Init(table.Bytes, table.Pos)
    result: dict[str, Any] = {}
    for attr, method in inspect.getmembers(options_class, inspect.isfunction):
        if attr.startswith("_") or attr.startswith(_SKIPPED_OPTION_METHODS):
            continue
        if attr.endswith(_SKIPPED_OPTION_SUFFIXES) or attr.endswith("AsNumpy"):
            continue
        if hasattr(options_class, attr + "AsNumpy"):
            value = getattr(options, attr + "AsNumpy")()
            value = tuple(value.tolist()) if isinstance(value, np.ndarray) else ()
        elif len(inspect.signature(method).parameters) == 1:
            value = getattr(options, attr)()
        else:
            continue
        result[_snake_case(attr)] = value
    return result


def _op_name(model: tflite.Model, op: tflite.Operator) -> str:
    code = model.OperatorCodes(op.OpcodeIndex())
    builtin = max(code.BuiltinCode(), code.DeprecatedBuiltinCode())
    if builtin == tflite.BuiltinOperator.CUSTOM:
        custom = code.CustomCode()
        return custom.decode() if custom else "CUSTOM"
    return BUILTIN_OPCODE2NAME.get(builtin, f"BUILTIN_{builtin}")


def _buffer_data(model: tflite.Model, raw: bytes, buffer_index: int) -> bytes | None:
    if buffer_index <= 0 or buffer_index >= model.BuffersLength():
        return None
    buffer = model.Buffers(buffer_index)
    if buffer.DataLength() > 0:
        return buffer.DataAsNumpy().tobytes()
    if buffer.Offset() > 1 and buffer.Size() > 0:
        return raw[buffer.Offset(): buffer.Offset() + buffer.Size()]
    return None


def _read_tensor(model: tflite.Model, raw: bytes, path: Path, sub: tflite.SubGraph,
                 index: int) -> TfliteTensor:
    t = sub.Tensors(index)
    name = t.Name().decode() if t.Name() else f"tensor_{index}"
    shape = tuple(int(d) for d in t.ShapeAsNumpy()) if t.ShapeLength() else ()
    if t.Type() not in _NUMPY_DTYPES:
        raise ModelError(f"{path.name}: tensor {name} has unsupported element type {t.Type()}")
    dtype = _NUMPY_DTYPES[t.Type()]
    data = _buffer_data(model, raw, t.Buffer())
    array = None
    if data is not None:
        array = np.frombuffer(data, dtype=dtype).reshape(shape).copy()
    return TfliteTensor(index, name, shape, dtype, array)


def read_tflite(path: Path | str) -> TfliteGraph:
    """Parse ``path`` (a ``.tflite`` file) into a :class:`TfliteGraph`.

    fp16 → fp32 ``DEQUANTIZE`` of constants is folded; any other ``DEQUANTIZE`` raises
    :class:`~app.errors.UnsupportedOpError`.
    """
    path = Path(path)
    try:
        raw = path.read_bytes()
        model = tflite.Model.GetRootAsModel(raw, 0)
        if model.SubgraphsLength() < 1:
            raise ModelError(f"{path} holds no subgraph")
        sub = model.Subgraphs(0)
        tensors = [_read_tensor(model, raw, path, sub, i) for i in range(sub.TensorsLength())]
        ops = []
        for i in range(sub.OperatorsLength()):
            op = sub.Operators(i)
            ops.append(TfliteOp(
                index=i,
                name=_op_name(model, op),
                inputs=tuple(int(v) for v in op.InputsAsNumpy()) if op.InputsLength() else (),
                outputs=tuple(int(v) for v in op.OutputsAsNumpy()) if op.OutputsLength() else (),
                options=_read_options(op),
            ))
        inputs = tuple(int(v) for v in sub.InputsAsNumpy())
        outputs = tuple(int(v) for v in sub.OutputsAsNumpy())
    except OSError as exc:
        raise ModelError(f"cannot read model file {path}: {exc}") from exc
    except (ValueError, IndexError, TypeError, AttributeError) as exc:
        raise ModelError(f"{path} is not a valid TFLite flatbuffer: {exc}") from exc
    kept = []
    for op in ops:
        if op.name != "DEQUANTIZE":
            kept.append(op)
            continue
        source = tensors[op.inputs[0]]
        target = tensors[op.outputs[0]]
        if source.data is None or source.dtype != np.float16:
            raise UnsupportedOpError(
                f"DEQUANTIZE (operator #{op.index}) in {path.name}: only float16 constants "
                f"can be dequantized, found a {source.dtype} "
                f"{'constant' if source.is_constant else 'activation'} ({source.name})"
            )
        tensors[target.index] = TfliteTensor(
            target.index, target.name, target.shape, np.dtype(np.float32),
            source.data.astype(np.float32).reshape(target.shape),
        )
    return TfliteGraph(path, tuple(tensors), tuple(kept), inputs, outputs)
