"""Regenerate ``tests/data/hands/mediapipe_reference.json`` with the official runtime.

What the accuracy tests compare the torch port against: the hands that MediaPipe 0.10.21's
``mp.solutions.hands`` (static images, model_complexity 1, up to 2 hands, min detection
confidence 0.5) finds in every photo of ``tests/data/hands``. Not run by the tests or CI.

    python3 tests/data/regenerate_reference.py [--venv DIR]

With ``mediapipe`` not importable, the script makes a side virtual environment (``--venv``,
by default ``.mediapipe-venv`` beside the repository's ``.venv``; Python ≤ 3.12), installs
``mediapipe==0.10.21`` into it with pip and runs itself there. The project's own
environment never gets mediapipe.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import venv
from pathlib import Path

MEDIAPIPE_VERSION = "0.10.21"
HANDS_DIR = Path(__file__).resolve().parent / "hands"
REFERENCE = HANDS_DIR / "mediapipe_reference.json"
DEFAULT_VENV = Path(__file__).resolve().parents[2] / ".mediapipe-venv"
SETTINGS = dict(static_image_mode=True, model_complexity=1, max_num_hands=2,
                min_detection_confidence=0.5)


def _reexec_in_side_venv(folder: Path, out: Path) -> int:
    """Create ``folder`` (once), install mediapipe there and run this script with it."""
    python = folder / "bin" / "python"
    if not python.exists():
        print(f"creating a side environment in {folder} for mediapipe=={MEDIAPIPE_VERSION}",
              file=sys.stderr)
        venv.create(folder, with_pip=True)
    subprocess.run([str(python), "-m", "pip", "install", "--disable-pip-version-check",
                    f"mediapipe=={MEDIAPIPE_VERSION}"], check=True)
    return subprocess.run([str(python), __file__, "--in-side-venv", "--out", str(out)]).returncode


def _run_mediapipe() -> dict:
    """{image name: [{label, score, px: 21 × [x px, y px, z]}]} for every photo."""
    import cv2
    import mediapipe as mp

    if mp.__version__ != MEDIAPIPE_VERSION:
        raise SystemExit(f"mediapipe {mp.__version__} found, {MEDIAPIPE_VERSION} needed")
    images = {}
    with mp.solutions.hands.Hands(**SETTINGS) as hands:
        for path in sorted(HANDS_DIR.glob("*.jpg")):
            bgr = cv2.imread(str(path))
            height, width = bgr.shape[:2]
            result = hands.process(cv2.cvtColor(bgr, cv2.COLOR_BGR2RGB))
            found = []
            for marks, side in zip(result.multi_hand_landmarks or [],
                                   result.multi_handedness or []):
                best = side.classification[0]
                found.append({"label": best.label, "score": best.score,
                              "px": [[p.x * width, p.y * height, p.z] for p in marks.landmark]})
            images[path.name] = found
            print(f"{path.name}: {len(found)} hand(s)", file=sys.stderr)
    return images


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--venv", type=Path, default=DEFAULT_VENV,
                        help="side environment for mediapipe (created when missing)")
    parser.add_argument("--out", type=Path, default=REFERENCE,
                        help="where to write the JSON (default: the one the tests read)")
    parser.add_argument("--in-side-venv", action="store_true", help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    try:
        import mediapipe  # noqa: F401
    except ImportError:
        if args.in_side_venv:
            raise SystemExit("mediapipe did not install in the side environment") from None
        return _reexec_in_side_venv(args.venv, args.out)
    settings = ", ".join(f"{k}={v}" for k, v in SETTINGS.items())
    reference = {
        "generator": f"MediaPipe Hands {MEDIAPIPE_VERSION} (mp.solutions.hands), {settings}",
        "units": "px: [x_px, y_px, z] per landmark, x/y in image pixels of the original "
                 "image, z relative depth as MediaPipe reports it (normalized by image width)",
        "images": _run_mediapipe(),
    }
    args.out.write_text(json.dumps(reference, indent=1) + "\n")
    print(f"wrote {args.out}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
