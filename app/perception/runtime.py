"""Model runners: one call interface over the torch port and the LiteRT reference.

A runner takes a batch of NHWC float32 images and returns the model's outputs in the
TFLite graph's output order, each with the batch as its leading dimension.
"""

from __future__ import annotations

from pathlib import Path
from typing import Protocol

import numpy as np

from app.errors import ModelError, choices_message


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
    num_threads: interpreter threads.
    """

    def __init__(self, path: Path | str, num_threads: int = 2) -> None:
        try:
            from ai_edge_litert.interpreter import Interpreter
        except ImportError as exc:
            raise ModelError(
                "the LiteRT backend needs ai-edge-litert: pip install ai-edge-litert"
            ) from exc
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


BACKENDS = ("torch", "litert")


def check_backend(backend: str) -> str:
    """Validate a backend name against :data:`BACKENDS`."""
    if backend not in BACKENDS:
        raise ModelError(choices_message("backend", backend, BACKENDS))
    return backend
