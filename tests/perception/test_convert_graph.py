"""The converter's handling of the graph itself: unknown operators, folded weights, padding,
and the runner factory's errors."""

from __future__ import annotations

import struct
from pathlib import Path

import numpy as np
import pytest
import tflite
import torch

from app.errors import ConfigError, InvalidInputError, ModelError, UnsupportedOpError
from app.perception.runtime import load_runner
from app.perception.tflite_reader import read_tflite
from app.perception.torch_graph import load_tflite_module
from app.perception.torch_ops import same_padding

_DEPRECATED_BUILTIN_CODE_SLOT = 4  # OperatorCode vtable slots (schema.fbs field order)
_BUILTIN_CODE_SLOT = 10


def _with_operator_replaced(source: Path, target: Path, old: int, new: int) -> None:
    """Copy a .tflite file with every use of builtin operator ``old`` turned into ``new``."""
    raw = bytearray(source.read_bytes())
    model = tflite.Model.GetRootAsModel(raw, 0)
    patched = 0
    for k in range(model.OperatorCodesLength()):
        code = model.OperatorCodes(k)
        if max(code.BuiltinCode(), code.DeprecatedBuiltinCode()) != old:
            continue
        for slot, fmt in ((_DEPRECATED_BUILTIN_CODE_SLOT, "<b"), (_BUILTIN_CODE_SLOT, "<i")):
            offset = code._tab.Offset(slot)
            if offset:
                struct.pack_into(fmt, raw, code._tab.Pos + offset, new)
                patched += 1
    assert patched, "the model does not use the operator to replace"
    target.write_bytes(bytes(raw))


@pytest.mark.slow
def test_unknown_operator_names_op_and_model(model_paths, tmp_path) -> None:
    patched = tmp_path / "landmark_with_hard_swish.tflite"
    _with_operator_replaced(model_paths["hand_landmark_lite.tflite"], patched,
                            tflite.BuiltinOperator.LOGISTIC, tflite.BuiltinOperator.HARD_SWISH)
    assert "HARD_SWISH" in read_tflite(patched).op_names()
    with pytest.raises(UnsupportedOpError) as info:
        load_tflite_module(patched)
    message = str(info.value)
    assert "HARD_SWISH" in message and patched.name in message
    assert "LOGISTIC" in message  # the list of supported operators
    with pytest.raises(UnsupportedOpError, match="HARD_SWISH"):
        load_runner(patched)


def test_float16_weights_are_folded_to_float32(model_paths) -> None:
    path = model_paths["palm_detection_full.tflite"]
    raw = tflite.Model.GetRootAsModel(path.read_bytes(), 0).Subgraphs(0)
    graph = read_tflite(path)
    assert "DEQUANTIZE" not in graph.op_names()
    assert raw.OperatorsLength() - len(graph.ops) == 133  # the file's DEQUANTIZE ops
    convs = [op for op in graph.ops if op.name == "CONV_2D"]
    assert len(convs) == 35
    weight = graph.tensors[convs[0].inputs[1]]
    assert weight.dtype == np.float32 and weight.data.dtype == np.float32
    assert weight.data.shape == (32, 5, 5, 3)
    assert np.isfinite(weight.data).all() and np.abs(weight.data).max() > 0


def test_same_padding_puts_the_extra_pixel_after() -> None:
    assert same_padding(112, kernel=3, stride=2, dilation=1) == (0, 1)
    assert same_padding(56, kernel=5, stride=2, dilation=1) == (1, 2)
    assert same_padding(28, kernel=5, stride=1, dilation=1) == (2, 2)
    assert same_padding(96, kernel=2, stride=2, dilation=1) == (0, 0)
    assert same_padding(7, kernel=3, stride=2, dilation=1) == (1, 1)


def test_load_runner_rejects_bad_names_devices_and_inputs(model_paths) -> None:
    with pytest.raises(ModelError, match="hand_landmark_full.tflite"):
        load_runner("hand_landmark_huge")
    with pytest.raises(ConfigError, match="valid choices: auto, cpu, cuda"):
        load_runner("hand_landmark_lite", device="tpu")
    with pytest.raises(ConfigError, match="CPU only"):
        load_runner("hand_landmark_lite", backend="litert", device="cuda")
    with pytest.raises(ModelError, match="valid choices: auto, openvino, torch, litert"):
        load_runner("hand_landmark_lite", backend="onnx")
    runner = load_runner(model_paths["hand_landmark_lite.tflite"], device="cpu")
    assert runner.input_hw == (224, 224)
    with pytest.raises(InvalidInputError, match=r"\(B, 224, 224, 3\)"):
        runner(np.zeros((1, 192, 192, 3), np.float32))
    with pytest.raises(InvalidInputError):
        runner(np.zeros((224, 224, 3), np.float32))
    with pytest.raises(InvalidInputError, match="uint8"):
        runner(np.zeros((1, 224, 224, 3), np.uint8))
    if not torch.cuda.is_available():
        with pytest.raises(ConfigError, match="sees 0 CUDA"):
            load_runner("hand_landmark_lite", device="cuda")


def test_fused_plan_merges_every_residual_add(model_paths) -> None:
    """Each residual ADD of the landmark network (9 of them) runs inside its convolution."""
    from app.perception.torch_fused import FusedCpuProgram

    module = load_tflite_module(model_paths["hand_landmark_full.tflite"])
    graph = read_tflite(model_paths["hand_landmark_full.tflite"])
    assert graph.op_names().count("ADD") == 9
    program = FusedCpuProgram(module)
    assert program.num_instructions == len(module.steps) - 9
