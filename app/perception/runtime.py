"""Model runners: one call interface over the runtimes of the torch port and LiteRT.

A runner takes a batch of NHWC float32 images and returns the model's outputs in the
TFLite graph's output order, each with the batch as its leading dimension. Backends:

- ``openvino``: the torch port exported to OpenVINO, float32 on the CPU
  (:mod:`app.perception.openvino_runner`), the CPU default;
- ``torch``: the torch port itself, on the CPU (oneDNN plan) or CUDA (float16);
- ``litert``: the official interpreter, the reference (CPU);
- ``auto``: torch on CUDA when the device resolves to a GPU. On the CPU,
  :class:`~app.perception.tracker.HandTracker` runs the runtime measured fastest on this
  machine for its two models (:mod:`app.perception.backend_choice`); a single model loaded
  with :func:`load_runner` and ``auto`` runs on openvino.
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Protocol

import numpy as np

from app.errors import ConfigError, ModelError, choices_message
from app.perception.runner_base import check_batch, default_threads

if TYPE_CHECKING:
    import torch


class ModelRunner(Protocol):
    """What the tracker needs of a model.

    input_hw: (height, width) of the model input in [px].
    """

    input_hw: tuple[int, int]

    def __call__(self, batch_nhwc: np.ndarray) -> list[np.ndarray]:
        """batch_nhwc: (B, H, W, 3) float32 RGB in [0, 1]. Returns outputs, each (B, ...)."""
        ...


class LiteRTRunner:
    """The official LiteRT interpreter (``ai-edge-litert``), the reference for the port.

    path: the ``.tflite`` file.
    num_threads: interpreter threads; default: the cores this process may use.
    """

    def __init__(self, path: Path | str, num_threads: int | None = None) -> None:
        if num_threads is None:
            num_threads = default_threads()
        try:
            from ai_edge_litert.interpreter import Interpreter
        except ImportError as exc:
            raise ModelError(
                "the LiteRT backend needs ai-edge-litert: pip install ai-edge-litert"
            ) from exc
        self.num_threads = int(num_threads)
        self._interpreter = Interpreter(model_path=str(path), num_threads=num_threads)
        self._interpreter.allocate_tensors()
        self._input = self._interpreter.get_input_details()[0]
        self._outputs = self._interpreter.get_output_details()
        _, h, w, _ = self._input["shape"]
        self.input_hw = (int(h), int(w))

    def __call__(self, batch_nhwc: np.ndarray) -> list[np.ndarray]:
        batch = np.ascontiguousarray(batch_nhwc, dtype=np.float32)
        results: list[list[np.ndarray]] = []
        for image in batch:
            self._interpreter.set_tensor(self._input["index"], image[None])
            self._interpreter.invoke()
            results.append([self._interpreter.get_tensor(o["index"]).copy()
                            for o in self._outputs])
        return [np.concatenate([r[i] for r in results], axis=0)
                for i in range(len(self._outputs))]


BACKENDS = ("auto", "openvino", "torch", "litert")


def check_backend(backend: str) -> str:
    """Validate a backend name against :data:`BACKENDS`."""
    if backend not in BACKENDS:
        raise ModelError(choices_message("backend", backend, BACKENDS))
    return backend


DEVICES = ("auto", "cpu", "cuda")


def gpu_driver_present() -> bool:
    """Whether a GPU driver torch could use is installed (NVIDIA's CUDA or AMD's HIP
    library, or NVIDIA's kernel driver); without one, ``device="auto"`` is the CPU and
    torch need not be imported to know it."""
    import ctypes.util

    return (Path("/proc/driver/nvidia").exists() or ctypes.util.find_library("cuda") is not None
            or ctypes.util.find_library("nvcuda") is not None
            or ctypes.util.find_library("amdhip64") is not None)


def runs_on_cpu(device: str) -> bool:
    """Whether ``device`` resolves to the CPU (see :func:`resolve_device`); imports torch
    only where a GPU driver is present."""
    if device == "cpu" or (device == "auto" and not gpu_driver_present()):
        return True
    return resolve_device(device).type == "cpu"


def resolve_device(device: str) -> torch.device:
    """``"auto"`` (CUDA when available, else CPU), ``"cpu"``, ``"cuda"`` or ``"cuda:N"``."""
    import torch

    if device == "auto":
        return torch.device("cuda" if torch.cuda.is_available() else "cpu")
    if device == "cpu":
        return torch.device("cpu")
    if isinstance(device, str) and (device == "cuda" or device.startswith("cuda:")):
        count = torch.cuda.device_count() if torch.cuda.is_available() else 0
        index = device.partition(":")[2] or "0"
        if not index.isdigit():
            raise ConfigError(f"device {device!r}: the GPU index must be a number, e.g. cuda:0")
        if int(index) >= count:
            raise ConfigError(f"device {device!r} requested but torch sees {count} CUDA "
                              f"GPU(s); use device='auto' or 'cpu'")
        return torch.device(device)
    raise ConfigError(choices_message("device", device, DEVICES + ("cuda:N",)))


class TorchRunner:
    """The torch port of a ``.tflite`` model (:mod:`app.perception.torch_graph`).

    path: the ``.tflite`` file.
    device: ``"auto"``, ``"cpu"``, ``"cuda"`` or ``"cuda:N"`` (see :func:`resolve_device`).
    half: run in float16; default: True on CUDA, False on CPU. Outputs are float32 either way.
    fused: on the CPU in float32, run the oneDNN plan of :mod:`app.perception.torch_fused`
        (same results, faster); False runs the module's plain ``forward``.
    num_threads: if given, sets torch's intra-op thread count (process-wide).
    """

    def __init__(self, path: Path | str, device: str = "auto", half: bool | None = None,
                 fused: bool = True, num_threads: int | None = None) -> None:
        import torch

        from app.perception.torch_fused import FusedCpuProgram, fused_cpu_available
        from app.perception.torch_graph import load_tflite_module

        if num_threads is not None:
            if num_threads < 1:
                raise ConfigError(f"num_threads must be >= 1, got {num_threads}")
            torch.set_num_threads(num_threads)
        self.path = Path(path)
        self.device = resolve_device(device)
        self.half = (self.device.type == "cuda") if half is None else bool(half)
        self._dtype = torch.float16 if self.half else torch.float32
        module = load_tflite_module(self.path)
        self.input_hw = module.input_hw
        self._module = module.to(self.device, self._dtype)
        self.fused = (fused and self.device.type == "cpu" and not self.half
                      and fused_cpu_available())
        self._forward = FusedCpuProgram(self._module) if self.fused else self._module

    def __call__(self, batch_nhwc: np.ndarray) -> list[np.ndarray]:
        import torch

        batch = check_batch(batch_nhwc, self.input_hw, self.path.name)
        x = torch.from_numpy(np.ascontiguousarray(batch, dtype=np.float32))
        with torch.inference_mode():
            outputs = self._forward(x.to(self.device, self._dtype))
            return [o.float().cpu().numpy() for o in outputs]


def resolve_model(name_or_path: Path | str) -> Path:
    """A model file: a name of :data:`~app.perception.weights.MODEL_FILES` (with or without
    ``.tflite``, fetched into the cache when needed) or the path of an existing file."""
    from app.perception.weights import MODEL_FILES, model_path

    name = str(name_or_path)
    for candidate in (name, name + ".tflite"):
        if candidate in MODEL_FILES:
            return model_path(candidate)
    path = Path(name_or_path)
    if path.is_file():
        return path
    raise ModelError(choices_message("model", name, sorted(MODEL_FILES))
                     + ", or the path of an existing .tflite file")


def resolve_backend(backend: str, device: str) -> str:
    """The backend that runs one model: ``auto`` becomes ``torch`` when ``device`` resolves
    to a GPU, else ``openvino`` (the tracker measures instead, see the module docstring).
    OpenVINO and LiteRT run on the CPU only."""
    check_backend(backend)
    if backend == "auto":
        return "torch" if resolve_device(device).type == "cuda" else "openvino"
    if backend in ("openvino", "litert") and device not in ("auto", "cpu"):
        raise ConfigError(f"the {backend} backend runs on the CPU only; got device {device!r}, "
                          f"valid choices: auto, cpu (or backend auto/torch for CUDA)")
    return backend


def load_runner(name_or_path: Path | str, backend: str = "auto", device: str = "auto",
                num_threads: int | None = None,
                batch_sizes: tuple[int, ...] = (1,)) -> ModelRunner:
    """A :class:`ModelRunner` for a model.

    name_or_path: e.g. ``"hand_landmark_full"`` or a path to a ``.tflite`` file.
    backend: one of :data:`BACKENDS` (see the module docstring).
    device: for torch, see :func:`resolve_device`; openvino and litert accept only "auto"
        and "cpu".
    num_threads: CPU threads (default: each runtime's default; torch's is process-wide).
    batch_sizes: the batch sizes to be ready for at start (OpenVINO compiles one model per
        batch size; other sizes compile on their first call; torch and LiteRT take any).
    """
    backend = resolve_backend(backend, device)
    path = resolve_model(name_or_path)
    if backend == "litert":
        return LiteRTRunner(path, num_threads=num_threads)
    if backend == "openvino":
        from app.perception.openvino_runner import OpenVINORunner

        return OpenVINORunner(path, num_threads=num_threads, batch_sizes=batch_sizes)
    return TorchRunner(path, device=device, num_threads=num_threads)
