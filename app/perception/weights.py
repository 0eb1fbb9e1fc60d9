"""MediaPipe Hands model files: fetch from the official wheel, verify, cache.

The four ``.tflite`` files ship inside the ``mediapipe==0.10.21`` wheel on the package
index. :func:`fetch_models` downloads that wheel with the ordinary pip client, reads the
files out of it, checks their sha256 and stores them in the user cache directory (the
machinery of :mod:`app.wheels`). The
weights are never part of this repository.

Where the files come from, in order:

1. ``HANDSFREE_MODEL_DIR``: a folder holding files the user already has (verified, never
   written to);
2. the cache, ``$HANDSFREE_CACHE_DIR`` or the platform's user cache dir + ``/handsfree``;
3. a download into the cache (only when ``download=True``).
"""

from __future__ import annotations

import os
import tempfile
from dataclasses import dataclass
from pathlib import Path

from app.errors import ModelError, WeightsUnavailableError, choices_message
from app.wheels import WheelMember, cache_root, download_wheel, extract_verified, sha256_of

MEDIAPIPE_VERSION = "0.10.21"
MODEL_DIR_ENV = "HANDSFREE_MODEL_DIR"


@dataclass(frozen=True)
class ModelFile:
    """One model file inside the mediapipe wheel.

    name: file name, e.g. ``hand_landmark_full.tflite``.
    wheel_path: path of the member inside the wheel.
    sha256: expected hex digest of the file.
    """

    name: str
    wheel_path: str
    sha256: str


MODEL_FILES: dict[str, ModelFile] = {
    m.name: m
    for m in (
        ModelFile(
            "palm_detection_full.tflite",
            "mediapipe/modules/palm_detection/palm_detection_full.tflite",
            "1b14e9422c6ad006cde6581a46c8b90dd573c07ab7f3934b5589e7cea3f89a54",
        ),
        ModelFile(
            "palm_detection_lite.tflite",
            "mediapipe/modules/palm_detection/palm_detection_lite.tflite",
            "e9a4aaddf90dda56a87235303cf00e4c2d3fb28725f68fd88772997dac905c18",
        ),
        ModelFile(
            "hand_landmark_full.tflite",
            "mediapipe/modules/hand_landmark/hand_landmark_full.tflite",
            "11c272b891e1a99ab034208e23937a8008388cf11ed2a9d776ed3d01d0ba00e3",
        ),
        ModelFile(
            "hand_landmark_lite.tflite",
            "mediapipe/modules/hand_landmark/hand_landmark_lite.tflite",
            "048edd3645c9bf7397d19a9f6e3a42957d6e414c9bea6598030a2e9b624156e6",
        ),
    )
}


def model_file_name(kind: str, variant: str) -> str:
    """File name of a model: kind ``"palm"`` or ``"landmark"``, variant ``"full"``/``"lite"``."""
    stems = {"palm": "palm_detection", "landmark": "hand_landmark"}
    if kind not in stems:
        raise ModelError(choices_message("model kind", kind, stems))
    if variant not in ("full", "lite"):
        raise ModelError(choices_message("model variant", variant, ("full", "lite")))
    return f"{stems[kind]}_{variant}.tflite"


def cache_dir() -> Path:
    """The folder where fetched model files are kept."""
    return cache_root() / "models" / f"mediapipe-{MEDIAPIPE_VERSION}"


def _verified(path: Path, model: ModelFile) -> bool:
    return path.is_file() and sha256_of(path) == model.sha256


def _unavailable_message(missing: list[str], reason: str) -> str:
    names = ", ".join(missing)
    return (
        f"MediaPipe model files not available: {names}. {reason}\n"
        f"Run 'handsfree models fetch' while the package index is reachable "
        f"(it downloads mediapipe=={MEDIAPIPE_VERSION} with pip and caches the files in "
        f"{cache_dir()}), or put the files (from that wheel's mediapipe/modules/palm_detection/ "
        f"and mediapipe/modules/hand_landmark/) in a folder and set {MODEL_DIR_ENV} to it."
    )


def model_path(name: str, download: bool = True) -> Path:
    """Path of a verified model file, fetching the wheel into the cache when needed.

    name: a key of :data:`MODEL_FILES`, e.g. ``"hand_landmark_full.tflite"``.
    download: fetch the wheel when the file is not cached.
    """
    if name not in MODEL_FILES:
        raise ModelError(choices_message("model file", name, MODEL_FILES))
    model = MODEL_FILES[name]
    user_dir = os.environ.get(MODEL_DIR_ENV)
    if user_dir:
        path = Path(user_dir) / name
        if not path.is_file():
            raise WeightsUnavailableError(
                f"{MODEL_DIR_ENV}={user_dir} does not contain {name}; put the file there "
                f"or unset {MODEL_DIR_ENV} to use the cache."
            )
        if sha256_of(path) != model.sha256:
            raise ModelError(
                f"{path} does not match the sha256 of mediapipe=={MEDIAPIPE_VERSION}'s {name} "
                f"(expected {model.sha256}); replace it with the file from that wheel."
            )
        return path
    path = cache_dir() / name
    if _verified(path, model):
        return path
    if not download:
        raise WeightsUnavailableError(_unavailable_message([name], "Nothing is cached."))
    fetch_models()
    return path


def fetch_models(force: bool = False) -> dict[str, Path]:
    """Download the mediapipe wheel, extract and verify the four model files.

    force: download again even when every file is cached and verified.
    Returns the cached path of every file, by name.
    """
    target = cache_dir()
    paths = {name: target / name for name in MODEL_FILES}
    if not force and all(_verified(paths[n], m) for n, m in MODEL_FILES.items()):
        return paths
    target.mkdir(parents=True, exist_ok=True)

    def unavailable(reason: str) -> WeightsUnavailableError:
        return WeightsUnavailableError(_unavailable_message(sorted(MODEL_FILES), reason))

    def corrupt(problem: str) -> ModelError:
        return ModelError(f"{problem}; the download may be corrupt, run "
                          "'handsfree models fetch --force'.")

    members = [WheelMember(m.wheel_path, m.sha256, m.name) for m in MODEL_FILES.values()]
    with tempfile.TemporaryDirectory(prefix="handsfree-wheel-") as tmp:
        wheel = download_wheel(
            f"mediapipe=={MEDIAPIPE_VERSION}", Path(tmp),
            what=f"mediapipe=={MEDIAPIPE_VERSION} (about 36 MB) for its hand models",
            platform_args=("--python-version", "3.11", "--platform", "manylinux_2_28_x86_64"),
            failure=unavailable)
        extract_verified(wheel, members, target, desc="extracting models", mismatch=corrupt)
    return paths


def verify_models() -> dict[str, bool]:
    """Whether each model file is present and matches its sha256 (no download)."""
    status = {}
    for name in MODEL_FILES:
        try:
            model_path(name, download=False)
            status[name] = True
        except ModelError:
            status[name] = False
    return status


def cli(argv: list[str]) -> int:
    """``handsfree models fetch|path|verify``."""
    import argparse

    parser = argparse.ArgumentParser(prog="handsfree models", description=__doc__.split("\n")[0])
    sub = parser.add_subparsers(dest="action", required=True)
    fetch = sub.add_parser("fetch", help="download and cache the model files")
    fetch.add_argument("--force", action="store_true", help="download even when cached")
    sub.add_parser("path", help="print where the model files are looked for")
    sub.add_parser("verify", help="check the cached or user-provided files")
    args = parser.parse_args(argv)
    if args.action == "fetch":
        if os.environ.get(MODEL_DIR_ENV):
            print(f"{MODEL_DIR_ENV} is set; checking the files there instead of downloading.")
            for name in MODEL_FILES:
                print(model_path(name, download=False))
            return 0
        for path in fetch_models(force=args.force).values():
            print(path)
        return 0
    if args.action == "path":
        print(os.environ.get(MODEL_DIR_ENV) or cache_dir())
        return 0
    ok = verify_models()
    for name, good in ok.items():
        print(f"{'ok     ' if good else 'MISSING'} {name}")
    return 0 if all(ok.values()) else 1
