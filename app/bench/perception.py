"""``handsfree bench perception``: the hand tracker's runtimes side by side, in one run.

Backends (``--backends``, default all three): ``openvino`` (the default CPU runtime),
``torch`` (the fallback) and ``litert`` (the official interpreter, the reference). Every
measurement is interleaved: each frame (or model call) goes through every backend in
turn before the next one, so all see the same inputs under the same load.

- ``models``: the models alone on fixed real inputs made from the first frame (the palm
  detector's letterboxed frame; the landmark model's crop of the hand found, and for two
  hands the crops of two hands, or that crop and its mirror image): landmark at batch 1
  (one hand) and 2 (two hands; LiteRT runs them as two calls), palm at batch 1.
- ``tracking``: :meth:`HandTracker.process` on a photo of a hand fitted into a 640×480
  frame that drifts a few pixels each frame (the palm detector runs only while fewer than
  ``max_hands`` hands are tracked).
- ``detect``: :meth:`HandTracker.detect` (palm detection on every frame).
- start-up (:mod:`app.bench.perception_startup`), unless ``--no-startup``.

It also prints what the default (``auto``) runs on this CPU and the timing behind that
choice (:mod:`app.perception.backend_choice`; measured now when no choice is kept yet).

Prints the load average before and after; a run is called quiet only when both are below
:data:`app.bench.stats.QUIET_LOAD`, else it is labelled NOT QUIET and its figures are not the figures.
"""

from __future__ import annotations

import argparse
import math
import os
import sys
import time
from pathlib import Path

import cv2
import numpy as np

from app.bench.stats import load_line, markdown_table, quiet_verdict, summarize_ms
from app.config import REPO_ROOT
from app.errors import ConfigError

FRAME_WH = (640, 480)
"""Size of the benchmark frame (width, height) in [px]."""

DEFAULT_PHOTO = "four_0c960166-75b0-4c1b-a3cc-2ddbd5a21703.jpg"
"""One-hand photo from the project's test data, used when ``--image`` is not given."""

BACKENDS = ("openvino", "torch", "litert")

STAGE_LABELS = {
    "preprocess": "pre-processing",
    "palm": "palm model",
    "landmark": "landmark model",
    "postprocess": "post-processing",
    "total": "frame",
}


def default_image() -> Path:
    """The test photo in the repository (``tests/data/hands``)."""
    path = REPO_ROOT / "tests" / "data" / "hands" / DEFAULT_PHOTO
    if not path.is_file():
        raise ConfigError(f"no default photo at {path}; pass --image PATH, a photo of a hand")
    return path


def video_frames(photo_bgr: np.ndarray, count: int) -> list[np.ndarray]:
    """``count`` 640×480 frames of the photo, fitted inside and drifting up to ±8 px.

    photo_bgr: (H, W, 3) uint8. Returns (480, 640, 3) uint8 frames.
    """
    w, h = FRAME_WH
    scale = min(w / photo_bgr.shape[1], h / photo_bgr.shape[0])
    frames = []
    for k in range(count):
        du = (w - scale * photo_bgr.shape[1]) / 2 + 8.0 * math.sin(k / 6.0)
        dv = (h - scale * photo_bgr.shape[0]) / 2 + 4.0 * math.cos(k / 9.0)
        M = np.array([[scale, 0.0, du], [0.0, scale, dv]])
        frames.append(cv2.warpAffine(photo_bgr, M, (w, h), flags=cv2.INTER_LINEAR,
                                     borderMode=cv2.BORDER_REPLICATE))
    return frames


Samples = dict[str, dict[str, list[float]]]
"""Per backend, per row label, the latencies in [s]."""


def run_mode(trackers: dict, mode: str, frames: list[np.ndarray], warmup: int) -> Samples:
    """Per backend and stage, the latencies in [s] of every measured frame."""
    samples: Samples = {b: {} for b in trackers}
    for tracker in trackers.values():
        tracker.reset()
    for k, frame in enumerate(frames):
        for backend, tracker in trackers.items():
            getattr(tracker, "process" if mode == "tracking" else "detect")(frame)
            if k < warmup:
                continue
            for stage, ms in tracker.last_timings.ms.items():
                samples[backend].setdefault(STAGE_LABELS[stage], []).append(ms / 1e3)
    return samples


ModelInputs = dict[str, tuple[str, np.ndarray]]
"""Per row label, the tracker's model attribute and its (B, H, W, 3) float32 input."""


def model_inputs(tracker, frame_bgr: np.ndarray, hands: list) -> ModelInputs:
    """The models' inputs as ``tracker`` makes them from ``frame_bgr`` and the ``hands``
    (at least one) it detected there.

    Palm: the letterboxed frame. Landmark ×1: the crop of the best hand's ROI; ×2: the
    crops of the two best hands, or that crop and its mirror image when there is one hand.
    """
    from app.perception.crop import crop_for_roi, letterbox_roi, to_model_input, warp

    size = tracker._landmark.input_hw[::-1]
    crops = [warp(frame_bgr, crop_for_roi(h.roi, size), replicate_border=True)
             for h in hands[:2]]
    if len(crops) == 1:
        crops.append(np.ascontiguousarray(crops[0][:, ::-1]))
    letterbox = crop_for_roi(letterbox_roi(frame_bgr.shape[:2]), tracker._palm.input_hw[::-1])
    return {
        "landmark ×1": ("_landmark", to_model_input(crops[:1])),
        "landmark ×2": ("_landmark", to_model_input(crops)),
        "palm ×1": ("_palm", to_model_input([warp(frame_bgr, letterbox,
                                                  replicate_border=False)])),
    }


def run_models(trackers: dict, inputs: ModelInputs, rounds: int, warmup: int) -> Samples:
    """The palm and landmark models of every tracker on fixed inputs, interleaved."""
    samples: Samples = {b: {} for b in trackers}
    for k in range(warmup + rounds):
        for label, (attr, x) in inputs.items():
            for backend, tracker in trackers.items():
                start = time.perf_counter()
                getattr(tracker, attr)(x)
                if k >= warmup:
                    samples[backend].setdefault(label, []).append(time.perf_counter() - start)
    return samples


def table(results: dict[str, Samples], backends: list[str]) -> str:
    """Markdown table: one row per mode and stage; ratios of medians against LiteRT."""
    header = ["mode", "stage"]
    for b in backends:
        header += [f"{b} median ms", f"{b} p95 ms"]
    against = [b for b in backends if b != "litert"] if "litert" in backends else []
    header += [f"{b} / LiteRT" for b in against]
    rows = []
    for mode, per_backend in results.items():
        labels = list(dict.fromkeys(k for b in backends for k in per_backend[b]))
        for label in labels:
            stats = {b: summarize_ms(per_backend[b].get(label, [])) for b in backends}
            row: list[object] = [mode, label]
            for b in backends:
                row += [stats[b]["median_ms"], stats[b]["p95_ms"]]
            ref = stats.get("litert", {}).get("median_ms", float("nan"))
            row += [f"{stats[b]['median_ms'] / ref:.2f}" if ref > 0 else "n/a" for b in against]
            rows.append(row)
    return markdown_table(header, rows)


INT8 = "openvino-int8"


def int8_tracker(trackers: dict, args: argparse.Namespace):
    """A copy of the openvino tracker whose two models are NNCF's int8 quantization,
    calibrated on the test photos (:mod:`app.perception.int8`)."""
    from app.perception import HandTracker
    from app.perception.int8 import Int8Runner, calibration_batches

    if "openvino" not in trackers:
        raise ConfigError("--int8 quantizes the openvino models: keep openvino in --backends")
    floats = trackers["openvino"]
    photos = [image for image in (cv2.imread(str(p))
                                  for p in sorted(default_image().parent.glob("*.jpg")))
              if image is not None]
    landmark, palm = calibration_batches(floats, [video_frames(p, 1)[0] for p in photos])
    print(f"bench perception: quantizing to int8 on {len(landmark)} hand crops and "
          f"{len(palm)} frames…", file=sys.stderr)
    tracker = HandTracker(args.model, device="cpu", max_hands=args.max_hands,
                          backend="openvino", num_threads=args.threads)
    tracker._landmark = Int8Runner(floats._landmark, landmark)
    tracker._palm = Int8Runner(floats._palm, palm)
    return tracker


def litert_available() -> bool:
    try:
        import ai_edge_litert.interpreter  # noqa: F401
    except ImportError:
        return False
    return True


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="handsfree bench perception",
                                     description=__doc__.split("\n")[0])
    parser.add_argument("--frames", type=int, default=300, help="measured frames per mode")
    parser.add_argument("--warmup", type=int, default=10, help="unmeasured frames first")
    parser.add_argument("--model", default="full", choices=["full", "lite"])
    parser.add_argument("--max-hands", type=int, default=1,
                        help="hands tracked (the app's default is 1)")
    parser.add_argument("--device", default="auto",
                        help="device of the torch backend: auto, cpu, cuda")
    parser.add_argument("--image", type=Path, default=None,
                        help=f"photo of a hand (default: the test photo {DEFAULT_PHOTO})")
    parser.add_argument("--threads", type=int, default=None,
                        help="threads of every runtime (default: each runtime's default)")
    parser.add_argument("--backends", default=",".join(BACKENDS),
                        help=f"comma-separated, from {', '.join(BACKENDS)}")
    parser.add_argument("--no-litert", action="store_true", help="leave LiteRT out")
    parser.add_argument("--no-startup", action="store_true", help="skip the start-up rows")
    parser.add_argument("--int8", action="store_true",
                        help="also openvino-int8: the OpenVINO models quantized by NNCF "
                             "(pip install nncf), calibrated on the test photos")
    return parser


def _backends(args: argparse.Namespace) -> list[str]:
    backends = [b.strip() for b in args.backends.split(",") if b.strip()]
    unknown = [b for b in backends if b not in BACKENDS]
    if unknown or not backends:
        raise ConfigError(f"--backends {args.backends!r}: valid choices are "
                          f"{', '.join(BACKENDS)}, comma-separated")
    if args.no_litert or not litert_available():
        backends = [b for b in backends if b != "litert"]
    return backends


def cli(argv: list[str]) -> int:
    """``handsfree bench perception [--frames N] [--backends …] [--image PATH] …``."""
    args = _parser().parse_args(argv)
    if args.frames < 1 or args.warmup < 0:
        raise ConfigError(f"--frames must be >= 1 and --warmup >= 0, got {args.frames}, "
                          f"{args.warmup}")
    if args.threads is not None and args.threads < 1:
        raise ConfigError(f"--threads must be >= 1, got {args.threads}")
    backends = _backends(args)
    import torch

    from app.perception import HandTracker

    path = args.image or default_image()
    photo = cv2.imread(str(path))
    if photo is None:
        raise ConfigError(f"cannot read an image from {path}")
    load_before = os.getloadavg()
    trackers = {b: HandTracker(args.model, device=args.device if b == "torch" else "cpu",
                               max_hands=args.max_hands, backend=b,
                               num_threads=args.threads) for b in backends}
    frames = video_frames(photo, args.warmup + args.frames)
    found = trackers[backends[0]].detect(frames[0])
    if not found:
        raise ConfigError(f"no hand found in {path}; pass --image with a photo of a hand")
    hands = len(found)
    inputs = model_inputs(trackers[backends[0]], frames[0], found)
    if args.int8:
        trackers[INT8] = int8_tracker(trackers, args)
        backends.append(INT8)
    print(f"bench perception: {len(frames)} frames per mode, backends {', '.join(backends)}",
          file=sys.stderr)
    results = {}
    start = time.perf_counter()
    results["models"] = run_models(trackers, inputs, args.frames, args.warmup)
    print(f"  models: {time.perf_counter() - start:.1f} s", file=sys.stderr)
    for mode in ("tracking", "detect"):
        start = time.perf_counter()
        results[mode] = run_mode(trackers, mode, frames, args.warmup)
        print(f"  {mode}: {time.perf_counter() - start:.1f} s", file=sys.stderr)
    startup = None
    if not args.no_startup:
        from app.bench.perception_startup import measure_startup, startup_table

        startup = startup_table(measure_startup([b for b in backends if b != INT8],
                                                args.model, path))
    from app.perception.backend_choice import CPU_BACKENDS, choose_cpu_backend

    auto = choose_cpu_backend(args.model, args.threads, log=lambda message: None)
    load_after = os.getloadavg()
    threads = {b: getattr(t._landmark, "num_threads", None) for b, t in trackers.items()}
    threads["torch"] = torch.get_num_threads() if "torch" in trackers else None
    print(f"Hand tracker, model {args.model}, {FRAME_WH[0]}x{FRAME_WH[1]} frame with "
          f"{hands} hand(s) of {path.name}, max_hands {args.max_hands}; {args.frames} frames "
          f"per mode after {args.warmup} warm-up; threads "
          + ", ".join(f"{b} {n}" for b, n in threads.items() if n is not None)
          + f"; torch {torch.__version__}, {os.cpu_count()} CPU cores, OMP_WAIT_POLICY "
          f"{os.environ.get('OMP_WAIT_POLICY', 'unset')}.")
    print(load_line("before", load_before))
    print(load_line("after", load_after))
    print(f"Run: {quiet_verdict(load_before[0], load_after[0])}.")
    print(f"Default (auto): {auto.message()}.\n")
    print("Precision: " + ", ".join(f"{b} {'int8' if b == INT8 else 'f32'}" for b in backends)
          + (f"; {INT8} offered to auto: {'yes' if INT8 in CPU_BACKENDS else 'no'} (the "
             "accuracy bar, tests/perception/test_precision_bar.py)" if INT8 in backends
             else "") + ".\n")
    print(table(results, backends))
    if startup:
        print("\n" + startup)
    if "litert" not in backends:
        print("\nLiteRT not measured (pip install ai-edge-litert, or it was left out).")
    return 0
