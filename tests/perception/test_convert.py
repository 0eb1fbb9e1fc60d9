"""The torch port of the four MediaPipe models, run by torch and by OpenVINO, against the
official LiteRT interpreter.

Agreement criterion (issue 2): per output, max |torch − LiteRT| ≤ 1e-3 × max |LiteRT|.
Batches hold several images, so the port's batch handling (the files are saved with
batch 1; LiteRT runs them one by one) is checked on every comparison.
"""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np
import pytest

from app.perception.openvino_runner import OpenVINORunner
from app.perception.runtime import LiteRTRunner, ModelRunner, TorchRunner

MODELS = (
    "palm_detection_full.tflite",
    "palm_detection_lite.tflite",
    "hand_landmark_full.tflite",
    "hand_landmark_lite.tflite",
)
RELATIVE_TOLERANCE = 1e-3


@pytest.fixture(scope="module", params=[(m, b) for m in MODELS for b in ("openvino", "torch")],
                ids=lambda p: f"{p[0].split('.')[0]}-{p[1]}")
def runners(request, model_paths) -> tuple[str, ModelRunner, LiteRTRunner]:
    """A CPU runner of the port (OpenVINO, the default; or torch's oneDNN fused plan) and
    LiteRT, for one model."""
    name, backend = request.param
    path = model_paths[name]
    if backend == "openvino":
        runner = OpenVINORunner(path)
    else:
        runner = TorchRunner(path, device="cpu")
        assert runner.fused, "this torch build should have oneDNN; the fast path is untested"
    return f"{name} ({backend})", runner, LiteRTRunner(path)


def _hand_images(testdata: Path, reference: dict[str, list[dict]]
                 ) -> list[tuple[np.ndarray, list[np.ndarray]]]:
    """(image BGR (H, W, 3) uint8, [keypoints (21, 2) in px per reference hand])."""
    images = []
    for name, hands in sorted(reference.items()):
        image = cv2.imread(str(testdata / "hands" / name))
        if image is None or not hands:
            continue
        images.append((image, [np.asarray(h["px"], dtype=np.float64)[:, :2] for h in hands]))
    return images


def _hand_crop(image_bgr: np.ndarray, keypoints_px: np.ndarray, size: int) -> np.ndarray:
    """An upright square around the hand, side twice its extent: (size, size, 3) RGB [0, 1]."""
    lo, hi = keypoints_px.min(axis=0), keypoints_px.max(axis=0)
    center = (lo + hi) / 2
    side = 2.0 * float((hi - lo).max())
    scale = size / side
    affine = np.array([[scale, 0, size / 2 - scale * center[0]],
                       [0, scale, size / 2 - scale * center[1]]])
    crop = cv2.warpAffine(image_bgr, affine, (size, size), flags=cv2.INTER_LINEAR)
    return cv2.cvtColor(crop, cv2.COLOR_BGR2RGB).astype(np.float32) / 255.0


def _letterbox(image_bgr: np.ndarray, size: int) -> np.ndarray:
    """The whole image, aspect kept, zero border: (size, size, 3) RGB in [0, 1]."""
    h, w = image_bgr.shape[:2]
    scale = size / max(h, w)
    resized = cv2.resize(image_bgr, (round(w * scale), round(h * scale)),
                         interpolation=cv2.INTER_AREA)
    out = np.zeros((size, size, 3), np.uint8)
    top, left = (size - resized.shape[0]) // 2, (size - resized.shape[1]) // 2
    out[top:top + resized.shape[0], left:left + resized.shape[1]] = resized
    return cv2.cvtColor(out, cv2.COLOR_BGR2RGB).astype(np.float32) / 255.0


def _assert_outputs_agree(name: str, ours: list[np.ndarray], theirs: list[np.ndarray]) -> None:
    assert len(ours) == len(theirs), name
    for k, (a, b) in enumerate(zip(ours, theirs)):
        assert a.shape == b.shape, f"{name} output {k}: {a.shape} vs LiteRT {b.shape}"
        assert a.dtype == np.float32
        error = float(np.abs(a - b).max())
        bound = RELATIVE_TOLERANCE * float(np.abs(b).max())
        assert error <= bound, f"{name} output {k}: max |diff| {error:.3g} > {bound:.3g}"


def test_random_inputs_match_litert(runners) -> None:
    name, torch_runner, litert_runner = runners
    h, w = torch_runner.input_hw
    batch = np.random.default_rng(2).random((3, h, w, 3), dtype=np.float32)
    _assert_outputs_agree(name, torch_runner(batch), litert_runner(batch))


@pytest.mark.parametrize("name", MODELS)
def test_plain_module_matches_litert(name, model_paths) -> None:
    """The unfused module (the path used on CUDA and as the reference) agrees too."""
    runner = TorchRunner(model_paths[name], device="cpu", fused=False)
    assert not runner.fused
    batch = np.random.default_rng(4).random((2, *runner.input_hw, 3), dtype=np.float32)
    _assert_outputs_agree(name, runner(batch), LiteRTRunner(model_paths[name])(batch))


def test_real_hand_images_match_litert(runners, testdata, hands_reference) -> None:
    name, torch_runner, litert_runner = runners
    h, _ = torch_runner.input_hw
    images = _hand_images(testdata, hands_reference)
    if "landmark" in name:
        batch = np.stack([_hand_crop(image, hands[0], h) for image, hands in images[:6]])
    else:
        batch = np.stack([_letterbox(image, h) for image, _ in images[:6]])
    ours, theirs = torch_runner(batch), litert_runner(batch)
    _assert_outputs_agree(name, ours, theirs)
    if "landmark" in name:
        # The crops are real hands: the model must say so, else this test checks little.
        assert np.median(theirs[1]) > 0.5
        assert np.median(ours[1]) > 0.5
    else:
        # A palm is found in every letterboxed photo (score logit > 0 ⇔ sigmoid > 0.5).
        assert (ours[1].max(axis=(1, 2)) > 0).all()


def test_batch_rows_are_independent(model_paths) -> None:
    runner = TorchRunner(model_paths["hand_landmark_lite.tflite"], device="cpu")
    batch = np.random.default_rng(3).random((2, 224, 224, 3), dtype=np.float32)
    together = runner(batch)
    for i in range(2):
        alone = runner(batch[i:i + 1])
        for a, b in zip(alone, together):
            np.testing.assert_allclose(a[0], b[i], rtol=1e-4, atol=1e-4)


def test_half_precision_module_agrees_within_float16_accuracy(model_paths) -> None:
    """The float16 path (what CUDA runs by default) converts every constant and buffer."""
    path = model_paths["hand_landmark_lite.tflite"]
    runner = TorchRunner(path, device="cpu", half=True)
    assert runner.half and not runner.fused
    batch = np.random.default_rng(5).random((1, 224, 224, 3), dtype=np.float32)
    ours, theirs = runner(batch), LiteRTRunner(path)(batch)
    for a, b in zip(ours, theirs):
        assert a.dtype == np.float32
        assert float(np.abs(a - b).max()) <= 2e-2 * float(np.abs(b).max())
