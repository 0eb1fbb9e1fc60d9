"""Start-up time of the hand tracker per backend, each in a fresh Python process.

For OpenVINO twice: with a cold IR cache (an empty temporary cache folder, so the torch
module is exported and converted) and then warm (the same folder, now filled). For
``auto`` twice too, in another empty cache folder: cold (every CPU runtime loaded and
timed, :mod:`app.perception.backend_choice`, the IR exported) and warm (the choice and the
IR read back). Each child
process imports :mod:`app.perception`, builds a ``HandTracker`` and runs ``detect`` once on
the photo; it reports the time of each step, the parent the whole process wall time
(interpreter start included).
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

from app.bench.stats import markdown_table
from app.config import REPO_ROOT
from app.errors import ConfigError

_CHILD = """
import json, sys, time
t0 = time.perf_counter()
import cv2
from app.perception import HandTracker
t1 = time.perf_counter()
tracker = HandTracker(sys.argv[1], device="cpu", max_hands=1, backend=sys.argv[2])
t2 = time.perf_counter()
tracker.detect(cv2.imread(sys.argv[3]))
t3 = time.perf_counter()
print(json.dumps({"import_s": t1 - t0, "build_s": t2 - t1, "first_detect_s": t3 - t2,
                  "backend": tracker.backend}))
"""


def _run_child(model: str, backend: str, photo: Path, env: dict[str, str]) -> dict[str, Any]:
    start = time.perf_counter()
    done = subprocess.run([sys.executable, "-c", _CHILD, model, backend, str(photo)],
                          cwd=REPO_ROOT, env=env, capture_output=True, text=True, timeout=600)
    if done.returncode != 0:
        raise ConfigError(f"start-up run of {backend} failed: {done.stderr.strip()[-400:]}")
    result = json.loads(done.stdout.strip().splitlines()[-1])
    result["process_s"] = time.perf_counter() - start
    return result


def measure_startup(backends: list[str], model: str, photo: Path) -> dict[str, dict]:
    """Per case (``"auto, cold cache"``, ``"auto, warm cache"``, ``"openvino, cold
    cache"``, ``"openvino, warm cache"``, ``"torch"``, …) the seconds of: import,
    HandTracker build, first detect, whole process; and the backend that ran."""
    from app.perception.weights import MODEL_DIR_ENV, model_file_name, model_path

    models = model_path(model_file_name("landmark", model)).parent
    model_path(model_file_name("palm", model))
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(
        p for p in (str(REPO_ROOT), os.environ.get("PYTHONPATH", "")) if p))
    env.setdefault(MODEL_DIR_ENV, str(models))
    results: dict[str, dict] = {}
    with tempfile.TemporaryDirectory(prefix="handsfree-startup-auto-") as cache:
        cold = dict(env, HANDSFREE_CACHE_DIR=cache)
        results["auto, cold cache"] = _run_child(model, "auto", photo, cold)
        results["auto, warm cache"] = _run_child(model, "auto", photo, cold)
    with tempfile.TemporaryDirectory(prefix="handsfree-startup-") as cache:
        for backend in backends:
            if backend == "openvino":
                cold = dict(env, HANDSFREE_CACHE_DIR=cache)
                results["openvino, cold cache"] = _run_child(model, backend, photo, cold)
                results["openvino, warm cache"] = _run_child(model, backend, photo, cold)
            else:
                results[backend] = _run_child(model, backend, photo, env)
    return results


def startup_table(results: dict[str, dict]) -> str:
    """Markdown table of :func:`measure_startup`'s results in [s]."""
    rows = [[case, r["backend"], r["import_s"], r["build_s"], r["first_detect_s"],
             r["process_s"]] for case, r in results.items()]
    return markdown_table(["start-up", "runs", "import s", "HandTracker() s",
                           "first detect s", "whole process s"], rows)
