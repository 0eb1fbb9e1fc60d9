"""int8 post-training quantization of the OpenVINO models, held to the float accuracy bar.

NNCF (``pip install nncf``) quantizes a float :class:`~app.perception.openvino_runner.
OpenVINORunner`'s IR (``nncf.quantize``, mixed preset: symmetric weights, asymmetric
activations; the landmark model's four fully connected heads stay float32), calibrated on
the inputs the tracker itself makes from photos of hands: the letterboxed frame for the
palm detector, and for the landmark model each hand's crop at jittered ROIs (centre
±5 % of the side, size ±10 %, rotation ±0.2 rad), the drift of tracking.

An int8 runtime is offered to ``auto`` (:data:`app.perception.backend_choice.
CPU_BACKENDS`) only if it passes the accuracy bar of ``tests/perception/
test_precision_bar.py`` against the float reference; the test fails when the offer and
the bar disagree, either way. Nothing here is used by the app at run time.

A quantized model is cached beside the float IR (:mod:`app.perception.ir_cache`), keyed by
what makes it: the float model's IR key, :data:`RECIPE`, NNCF's version and the sha256 of
every calibration batch; so a new model, runtime, recipe or calibration set quantizes
again, and an unchanged one reads the model NNCF made the last time.
"""

from __future__ import annotations

import hashlib
import json
import sys
from collections.abc import Callable, Iterable
from importlib.metadata import PackageNotFoundError, version
from pathlib import Path
from typing import Any

import numpy as np

from app.errors import ModelError
from app.perception import ir_cache
from app.perception.crop import crop_for_roi, letterbox_roi, to_model_input, warp
from app.perception.openvino_runner import OpenVINORunner, compile_static
from app.perception.runtime import check_batch
from app.types import Roi

JITTER_PER_HAND = 6
"""Jittered landmark crops per hand found in a calibration image."""

RECIPE = 1
"""Version of the quantization recipe (batch 1, ``nncf.quantize`` preset and ignored
heads): bump it whenever :class:`Int8Runner` quantizes differently, so that no cached
model of an old recipe is read."""


def _stderr(message: str) -> None:
    print(message, file=sys.stderr, flush=True)


def _import_nncf() -> Any:
    try:
        import nncf  # type: ignore[import-untyped,import-not-found,unused-ignore]
    except ImportError as exc:
        raise ModelError("int8 quantization needs NNCF: pip install nncf") from exc
    return nncf


def calibration_batches(tracker: Any, images_bgr: Iterable[np.ndarray], seed: int = 0
                        ) -> tuple[list[np.ndarray], list[np.ndarray]]:
    """(landmark inputs, palm inputs), each a list of (1, H, W, 3) float32 batches, as
    ``tracker`` (a float :class:`~app.perception.tracker.HandTracker`) makes them from
    ``images_bgr`` ((H, W, 3) uint8 BGR photos of hands)."""
    rng = np.random.default_rng(seed)
    landmark_size = tracker._landmark.input_hw[::-1]
    palm_size = tracker._palm.input_hw[::-1]
    landmark, palm = [], []
    for image in images_bgr:
        letterbox = crop_for_roi(letterbox_roi(image.shape[:2]), palm_size)
        palm.append(to_model_input([warp(image, letterbox, replicate_border=False)]))
        for hand in tracker.detect(image):
            roi = hand.roi
            for _ in range(JITTER_PER_HAND):
                side = float(roi.size_px[0])
                jittered = Roi(np.asarray(roi.center_px) + rng.normal(0.0, 0.05, 2) * side,
                               np.asarray(roi.size_px) * rng.uniform(0.9, 1.1),
                               float(roi.rotation_rad + rng.normal(0.0, 0.2)))
                crop = crop_for_roi(jittered, landmark_size)
                landmark.append(to_model_input([warp(image, crop, replicate_border=True)]))
    if not landmark:
        raise ModelError("no hand found in the calibration images; int8 needs photos of hands")
    return landmark, palm


def int8_key(float_runner: OpenVINORunner, batches: list[np.ndarray]) -> ir_cache.IrKey:
    """The cache key of ``float_runner``'s model quantized on ``batches``: its
    ``model_sha256`` is the sha256 of the float model's IR key, :data:`RECIPE`, NNCF's
    version and every batch (shape, dtype and bytes)."""
    try:
        nncf_version = version("nncf")
    except PackageNotFoundError as exc:
        raise ModelError("int8 quantization needs NNCF: pip install nncf") from exc
    float_key = float_runner.ir_key
    digest = hashlib.sha256(json.dumps({"float": float_key.as_dict(), "recipe": RECIPE,
                                        "nncf": nncf_version}, sort_keys=True).encode())
    for batch in batches:
        array = np.ascontiguousarray(batch)
        digest.update(f"{array.shape}{array.dtype}".encode())
        digest.update(array.tobytes())
    return ir_cache.IrKey(f"int8-{float_runner.path.name}", digest.hexdigest(),
                          float_key.openvino_version, float_key.torch_version)


class Int8Runner:
    """A float OpenVINO runner's model quantized to int8 (batch 1 only).

    float_runner: the :class:`OpenVINORunner` whose IR is quantized.
    batches: calibration inputs, each (1, H, W, 3) float32 in [0, 1].
    cache_root: folder of the IR cache; default :func:`app.perception.ir_cache.ir_cache_dir`.
    log: where the cache's messages go (default: stderr).

    Attributes: ``built`` (whether NNCF quantized it now rather than the cache holding it),
    ``ir_path`` (the cached ``model.xml``; None when it could not be cached).
    """

    def __init__(self, float_runner: OpenVINORunner, batches: list[np.ndarray],
                 cache_root: Path | None = None,
                 log: Callable[[str], None] = _stderr) -> None:
        import openvino as ov

        self.path = float_runner.path
        self.input_hw = float_runner.input_hw
        self.num_threads = float_runner.num_threads
        core = ov.Core()
        key = int8_key(float_runner, batches)
        xml, corrupt = ir_cache.cached_xml(key, cache_root)
        if corrupt:
            log(f"int8: the cached model of {self.path.name} is corrupt ({corrupt}); "
                "quantizing it again")
        self.built = xml is None
        self.ir_path: Path | None = xml
        if xml is not None:
            quantized = core.read_model(str(xml))
        else:
            quantized = self._quantize(float_runner, batches)
            try:
                self.ir_path = ir_cache.store(
                    key, lambda target: ov.save_model(quantized, str(target),
                                                      compress_to_fp16=False), cache_root)
            except OSError as exc:
                log(f"int8: {self.path.name} quantized but not cached ({exc})")
        self._request = compile_static(core, quantized, self.num_threads,
                                       self.path.name).create_infer_request()

    def _quantize(self, float_runner: OpenVINORunner, batches: list[np.ndarray]) -> Any:
        """NNCF's int8 model of ``float_runner``'s IR at batch 1, calibrated on ``batches``."""
        nncf = _import_nncf()
        import openvino as ov

        model = float_runner.ir_model.clone()
        model.reshape({model.inputs[0]: ov.PartialShape([1, *self.input_hw, 3])})
        heads = [op.get_friendly_name() for op in model.get_ordered_ops()
                 if op.get_type_name() == "MatMul"]
        return nncf.quantize(model, nncf.Dataset(batches), subset_size=len(batches),
                             preset=nncf.QuantizationPreset.MIXED,
                             ignored_scope=nncf.IgnoredScope(names=heads))

    def __call__(self, batch_nhwc: np.ndarray) -> list[np.ndarray]:
        """batch_nhwc: (B, H, W, 3) float RGB in [0, 1]; each image is one call."""
        batch = check_batch(batch_nhwc, self.input_hw, self.path.name)
        outputs = []
        for image in np.ascontiguousarray(batch, dtype=np.float32):
            self._request.infer(image[None], share_inputs=True, share_outputs=True)
            outputs.append([t.data.copy() for t in self._request.output_tensors])
        return [np.concatenate(parts) for parts in zip(*outputs)]
