"""``handsfree bench perception``: per-stage latency of the hand tracker, torch vs LiteRT.

A photo of a hand is fitted into a 640×480 frame that drifts a few pixels each frame, like
a camera image of a moving hand. Each mode runs every frame through one tracker per
backend, interleaved frame by frame so that both see the same inputs under the same load:

- ``tracking``: :meth:`HandTracker.process` (the palm detector runs only while fewer than
  ``max_hands`` hands are tracked);
- ``detect``: :meth:`HandTracker.detect` (palm detection on every frame).

Prints a Markdown table of median and p95 per stage (pre-processing, palm, landmark,
post-processing, and the whole frame) in [ms], and the torch/LiteRT ratio of the medians.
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

from app.bench.stats import markdown_table, summarize_ms
from app.config import REPO_ROOT
from app.errors import ConfigError

FRAME_WH = (640, 480)
"""Size of the benchmark frame (width, height) in [px]."""

DEFAULT_PHOTO = "four_0c960166-75b0-4c1b-a3cc-2ddbd5a21703.jpg"
"""One-hand photo from the project's test data, used when ``--image`` is not given."""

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


def run_mode(trackers: dict, mode: str, frames: list[np.ndarray],
             warmup: int) -> dict[str, dict[str, list[float]]]:
    """Per backend and stage, the latencies in [s] of every measured frame."""
    samples: dict[str, dict[str, list[float]]] = {b: {} for b in trackers}
    for tracker in trackers.values():
        tracker.reset()
    for k, frame in enumerate(frames):
        for backend, tracker in trackers.items():
            getattr(tracker, "process" if mode == "tracking" else "detect")(frame)
            if k < warmup:
                continue
            for stage, ms in tracker.last_timings.ms.items():
                samples[backend].setdefault(stage, []).append(ms / 1e3)
    return samples


def table(results: dict[str, dict[str, dict[str, list[float]]]], backends: list[str]) -> str:
    """Markdown table: one row per mode and stage."""
    header = ["mode", "stage"]
    for b in backends:
        header += [f"{b} median ms", f"{b} p95 ms"]
    if "litert" in backends and "torch" in backends:
        header.append("torch / LiteRT")
    rows = []
    for mode, per_backend in results.items():
        for stage, label in STAGE_LABELS.items():
            stats = {b: summarize_ms(per_backend[b].get(stage, [])) for b in backends}
            if all(s["n"] == 0 for s in stats.values()):
                continue
            row: list[object] = [mode, label]
            for b in backends:
                row += [stats[b]["median_ms"], stats[b]["p95_ms"]]
            if len(header) > len(row):
                t, r = stats["torch"]["median_ms"], stats["litert"]["median_ms"]
                row.append(f"{t / r:.2f}" if r > 0 else "n/a")
            rows.append(row)
    return markdown_table(header, rows)


def litert_available() -> bool:
    try:
        import ai_edge_litert.interpreter  # noqa: F401
    except ImportError:
        return False
    return True


def cli(argv: list[str]) -> int:
    """``handsfree bench perception [--frames N] [--model full|lite] [--image PATH] …``."""
    parser = argparse.ArgumentParser(prog="handsfree bench perception",
                                     description=__doc__.split("\n")[0])
    parser.add_argument("--frames", type=int, default=300, help="measured frames per mode")
    parser.add_argument("--warmup", type=int, default=10, help="unmeasured frames first")
    parser.add_argument("--model", default="full", choices=["full", "lite"])
    parser.add_argument("--max-hands", type=int, default=1,
                        help="hands tracked (the app's default is 1)")
    parser.add_argument("--device", default="auto", help="torch device: auto, cpu, cuda")
    parser.add_argument("--image", type=Path, default=None,
                        help=f"photo of a hand (default: the test photo {DEFAULT_PHOTO})")
    parser.add_argument("--threads", type=int, default=None,
                        help="torch intra-op threads (default: torch's own choice)")
    parser.add_argument("--no-litert", action="store_true", help="torch only")
    args = parser.parse_args(argv)
    if args.frames < 1 or args.warmup < 0:
        raise ConfigError(f"--frames must be >= 1 and --warmup >= 0, got {args.frames}, "
                          f"{args.warmup}")
    if args.threads is not None and args.threads < 1:
        raise ConfigError(f"--threads must be >= 1, got {args.threads}")
    import torch

    from app.perception import HandTracker

    if args.threads is not None:
        torch.set_num_threads(args.threads)

    path = args.image or default_image()
    photo = cv2.imread(str(path))
    if photo is None:
        raise ConfigError(f"cannot read an image from {path}")
    backends = ["torch"] + ([] if args.no_litert or not litert_available() else ["litert"])
    trackers = {b: HandTracker(args.model, device=args.device if b == "torch" else "cpu",
                               max_hands=args.max_hands, backend=b) for b in backends}
    frames = video_frames(photo, args.warmup + args.frames)
    hands = len(trackers["torch"].detect(frames[0]))
    if hands == 0:
        raise ConfigError(f"no hand found in {path}; pass --image with a photo of a hand")
    print(f"bench perception: {len(frames)} frames per mode, backends {', '.join(backends)}",
          file=sys.stderr)
    load_start = os.getloadavg()[0]
    results = {}
    for mode in ("tracking", "detect"):
        start = time.perf_counter()
        results[mode] = run_mode(trackers, mode, frames, args.warmup)
        print(f"  {mode}: {time.perf_counter() - start:.1f} s", file=sys.stderr)
    device = trackers["torch"].device
    print(f"Hand tracker, model {args.model}, {FRAME_WH[0]}x{FRAME_WH[1]} frame with "
          f"{hands} hand(s) of {path.name}, max_hands {args.max_hands}; {args.frames} frames "
          f"per mode after {args.warmup} warm-up; torch {torch.__version__} on {device} with "
          f"{torch.get_num_threads()} threads, {os.cpu_count()} CPU cores, load average "
          f"{load_start:.1f} at the start, OMP_WAIT_POLICY "
          f"{os.environ.get('OMP_WAIT_POLICY', 'unset')}.\n")
    print(table(results, backends))
    if "litert" not in backends:
        print("\nLiteRT not measured (pip install ai-edge-litert, or --no-litert was given).")
    return 0
