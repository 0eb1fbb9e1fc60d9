"""The CPU default runtime: the torch port of a model, exported to OpenVINO.

The torch module of :mod:`app.perception.torch_graph` stays the source of truth: it is what
is exported (``torch.export`` with a batch-2 example and a dynamic batch dimension, then
``openvino.convert_model``), and what runs on CUDA. The recipe, and why:

- H and W are set back to the model's static input size after conversion
  (``convert_model`` of an ExportedProgram leaves them dynamic); the batch stays dynamic
  in the IR (a batch-1 example would fix it at 1).
- One compiled model per batch size, each reshaped to a static batch before compiling
  (``batch_sizes`` at start, any other size on its first call). A dynamic-batch compiled
  model re-plans whenever the batch size changes, which costs CPU time on every call when
  one and two hands alternate.
- The IR is saved with float32 weights (``save_model`` compresses to float16 by default).
- Compiled with ``INFERENCE_PRECISION_HINT=f32``: on CPUs with bf16 units OpenVINO's
  default is bf16, which moved keypoints by up to 19 px in our trial. The compiled
  model's precision is read back and anything but f32 is refused.
- ``PERFORMANCE_HINT=LATENCY`` (one stream), ``INFERENCE_NUM_THREADS`` and
  ``ENABLE_CPU_PINNING`` set explicitly: pinned threads measured fastest on a busy
  machine (docs/performance.md has the figures).

Export happens once per model file and runtime version; the IR is cached by
:mod:`app.perception.ir_cache`. A fresh export is checked against the torch module on a
fixed input before it is cached. A warm start reads the IR and never imports torch.
"""

from __future__ import annotations

import sys
import time
from collections.abc import Callable
from importlib.metadata import version
from pathlib import Path
from typing import Any

import numpy as np

from app.errors import ConfigError, ModelError
from app.perception import ir_cache
from app.perception.runner_base import check_batch, default_threads

MAX_BATCH = 16
"""Largest batch the exported model runs in one call (hands); larger ones run in parts."""

BATCH_SIZES = (1,)
"""Batch sizes compiled at start by default; others are compiled on their first call."""

PRECISION = "f32"

AGREEMENT = 1e-3
"""A fresh export must agree with the torch module within this × each output's magnitude."""


def _stderr(message: str) -> None:
    print(message, file=sys.stderr, flush=True)


def _import_openvino():
    try:
        import openvino
    except ImportError as exc:
        raise ModelError("the openvino backend needs OpenVINO: pip install openvino "
                         "(or run with --backend torch)") from exc
    return openvino


def export_ir(module: Any) -> Any:
    """The ``openvino.Model`` of a TfliteModule: dynamic batch, static H and W, float32."""
    import torch

    ov = _import_openvino()
    h, w = module.input_hw
    batch = torch.export.Dim("batch", min=1, max=MAX_BATCH)
    example = torch.zeros(2, h, w, 3)
    program = torch.export.export(module, (example,), dynamic_shapes=({0: batch},))
    model = ov.convert_model(program)
    model.reshape({model.inputs[0]: ov.PartialShape([-1, h, w, 3])})
    return model


def _probe(h: int, w: int) -> np.ndarray:
    """A fixed batch of two (2, h, w, 3) float32 images in [0, 1]."""
    return np.random.default_rng(11).random((2, h, w, 3), dtype=np.float32)


class OpenVINORunner:
    """A ``.tflite`` model's torch port, run by OpenVINO on the CPU in float32.

    path: the ``.tflite`` file.
    num_threads: inference threads; default :func:`default_threads`.
    cache_root: folder of the IR cache; default :func:`app.perception.ir_cache.ir_cache_dir`.
    core: an ``openvino.Core`` to compile with (default: a new one); whatever precision
        is set on it, the model is compiled in f32.
    log: where progress messages of a first start go (default: stderr).
    batch_sizes: batch sizes to compile at start (1..:data:`MAX_BATCH`); a batch of
        another size compiles its model on its first call (a fraction of a second).

    Attributes: ``input_hw`` (H, W) in [px]; ``num_threads``; ``ir_key`` (its IR cache
    key: the model file's sha256 and the runtimes' versions); ``ir_path``; ``built``
    (whether this start exported the IR rather than reading the cache); ``startup_s``
    (seconds from the constructor's start to compiled models); ``compiled_batch_sizes``.
    One instance is used by one thread at a time (one inference request per batch size).
    """

    def __init__(self, path: Path | str, num_threads: int | None = None,
                 cache_root: Path | None = None, core: Any = None,
                 log: Callable[[str], None] = _stderr,
                 batch_sizes: tuple[int, ...] = BATCH_SIZES) -> None:
        start = time.perf_counter()
        ov = _import_openvino()
        self.path = Path(path)
        self.num_threads = default_threads() if num_threads is None else int(num_threads)
        if self.num_threads < 1:
            raise ConfigError(f"num_threads must be >= 1, got {num_threads}")
        if not batch_sizes or any(not 1 <= int(b) <= MAX_BATCH for b in batch_sizes):
            raise ConfigError(f"batch_sizes must be sizes in 1..{MAX_BATCH}, got {batch_sizes}")
        key = self.ir_key = ir_cache.make_key(self.path, ov.__version__, version("torch"))
        self._core = ov.Core() if core is None else core
        model, module = self._read_or_export(self._core, key, cache_root, log)
        self.built = module is not None
        shape = model.inputs[0].get_partial_shape()
        self.input_hw = (shape[1].get_length(), shape[2].get_length())
        self._model = model
        self._requests: dict[int, Any] = {}
        """Per batch size, the inference request of its static compiled model."""
        for size in sorted(set(int(b) for b in batch_sizes)):
            self._request_for(size)
        if module is not None:
            self._check_against(module)
            try:
                self.ir_path: Path | None = ir_cache.store(
                    key, lambda target: ov.save_model(model, str(target),
                                                      compress_to_fp16=False), cache_root)
                log(f"OpenVINO: {self.path.name} exported and cached in "
                    f"{self.ir_path.parent} ({time.perf_counter() - start:.1f} s)")
            except OSError as exc:
                self.ir_path = None
                log(f"OpenVINO: {self.path.name} exported but not cached ({exc}); the next "
                    "start exports it again")
        else:
            self.ir_path = ir_cache.entry_dir(key, cache_root) / "model.xml"
        self.startup_s = time.perf_counter() - start

    def _read_or_export(self, core: Any, key: ir_cache.IrKey, cache_root: Path | None,
                        log: Callable[[str], None]) -> tuple[Any, Any]:
        """(openvino.Model, None) from a good cache entry, else (the fresh export, the
        torch module it was exported from); a corrupt or unreadable entry is removed."""
        xml, corrupt = ir_cache.cached_xml(key, cache_root)
        if corrupt:
            log(f"OpenVINO: the cached IR of {self.path.name} is corrupt ({corrupt}); "
                "rebuilding it")
        if xml is not None:
            try:
                return core.read_model(str(xml)), None
            except RuntimeError as exc:
                log(f"OpenVINO: cannot read the cached IR of {self.path.name} ({exc}); "
                    "rebuilding it")
                ir_cache.remove_entry(key, cache_root)
        from app.perception.torch_graph import load_tflite_module

        log(f"OpenVINO: first start for {self.path.name} with OpenVINO "
            f"{key.openvino_version}: exporting the torch module (once per model file and "
            "runtime version)…")
        module = load_tflite_module(self.path)
        return export_ir(module), module

    def _request_for(self, size: int) -> Any:
        """The inference request of the model compiled for batch ``size`` (compiled now if
        it is the first batch of that size); a precision other than f32 is refused."""
        request = self._requests.get(size)
        if request is not None:
            return request
        import openvino as ov

        model = self._model.clone()
        h, w = self.input_hw
        model.reshape({model.inputs[0]: ov.PartialShape([size, h, w, 3])})
        compiled = compile_static(self._core, model, self.num_threads, self.path.name)
        self._requests[size] = request = compiled.create_infer_request()
        return request

    @property
    def ir_model(self) -> Any:
        """The ``openvino.Model`` read or exported (dynamic batch; do not modify it)."""
        return self._model

    @property
    def compiled_batch_sizes(self) -> tuple[int, ...]:
        """The batch sizes that have a compiled model so far."""
        return tuple(sorted(self._requests))

    @property
    def precision(self) -> str:
        """The compiled models' inference precision (``"f32"``; others are refused)."""
        return _precision(next(iter(self._requests.values())).get_compiled_model())

    def _check_against(self, module: Any) -> None:
        """Refuse an export whose outputs differ from the torch module's on the probe."""
        import torch

        probe = _probe(*self.input_hw)
        with torch.inference_mode():
            expected = [o.numpy() for o in module(torch.from_numpy(probe))]
        for k, (ours, theirs) in enumerate(zip(self(probe), expected)):
            scale = max(float(np.abs(theirs).max()), 1e-6)
            err = float(np.abs(ours.reshape(theirs.shape) - theirs).max())
            if err > AGREEMENT * scale:
                raise ModelError(
                    f"OpenVINO's export of {self.path.name} disagrees with the torch module "
                    f"on output {k} by {err:.3g} (magnitude {scale:.3g}); not cached; run "
                    "with --backend torch and report the OpenVINO version")

    def __call__(self, batch_nhwc: np.ndarray) -> list[np.ndarray]:
        """batch_nhwc: (B, H, W, 3) float RGB in [0, 1], B ≥ 1 (more than :data:`MAX_BATCH`
        run in parts). Returns the outputs in TFLite order, each (B, …) float32."""
        batch = check_batch(batch_nhwc, self.input_hw, self.path.name)
        if batch.shape[0] > MAX_BATCH:
            parts = [self(batch[i:i + MAX_BATCH]) for i in range(0, len(batch), MAX_BATCH)]
            return [np.concatenate(outputs) for outputs in zip(*parts)]
        request = self._request_for(batch.shape[0])
        request.infer(np.ascontiguousarray(batch, dtype=np.float32), share_inputs=True,
                      share_outputs=True)
        return [t.data.copy() for t in request.output_tensors]


def compile_static(core: Any, model: Any, num_threads: int, name: str) -> Any:
    """``model`` (static shapes) compiled for the CPU as every runner here compiles it:
    f32 inference precision (anything else is refused; int8 layers of a quantized model
    keep their own precision), latency hint, ``num_threads`` pinned threads.

    name: the model file's name, for the error message."""
    compiled = core.compile_model(model, "CPU", {
        "INFERENCE_PRECISION_HINT": PRECISION,
        "PERFORMANCE_HINT": "LATENCY",
        "INFERENCE_NUM_THREADS": num_threads,
        "ENABLE_CPU_PINNING": True,
    })
    precision = _precision(compiled)
    if precision != PRECISION:
        raise ModelError(f"OpenVINO compiled {name} in {precision}, not f32; "
                         "its keypoints would move by pixels; run with --backend torch")
    return compiled


def _precision(compiled: Any) -> str:
    """A compiled model's inference precision (``"f32"``, ``"bf16"``, ``"f16"``)."""
    value = compiled.get_property("INFERENCE_PRECISION_HINT")
    return value.get_type_name() if hasattr(value, "get_type_name") else str(value)
