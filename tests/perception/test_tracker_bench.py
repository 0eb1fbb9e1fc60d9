"""``handsfree bench perception`` runs and prints its tables and the load (timings not judged)."""

from __future__ import annotations

import pytest

from app.bench import perception
from app.bench.stats import quiet_verdict
from app.cli import main
from app.errors import ConfigError


@pytest.mark.slow
def test_bench_runs_the_three_runtimes_side_by_side_with_the_load(testdata, model_paths,
                                                                  capsys):
    image = testdata / "hands" / perception.DEFAULT_PHOTO
    assert main(["bench", "perception", "--frames", "3", "--warmup", "1", "--model", "lite",
                 "--image", str(image)]) == 0
    out = capsys.readouterr().out
    assert "load average before:" in out and "load average after:" in out
    assert ("Run: quiet" in out) != ("Run: NOT QUIET" in out)
    tables = [block for block in out.split("\n\n") if block.startswith("| ")]
    lines = tables[0].splitlines()
    for backend in ("openvino", "torch", "litert"):
        assert f"{backend} median ms" in lines[0] and f"{backend} p95 ms" in lines[0]
    assert "openvino / LiteRT" in lines[0] and "torch / LiteRT" in lines[0]
    rows = {tuple(cell.strip() for cell in line.strip("|").split("|")[:2]) for line in lines[2:]}
    for stage in ("pre-processing", "landmark model", "post-processing", "frame"):
        assert ("tracking", stage) in rows and ("detect", stage) in rows
    for call in ("landmark ×1", "landmark ×2", "palm ×1"):
        assert ("models", call) in rows
    # With one hand tracked, tracking mode never needs the palm detector after warm-up.
    assert ("detect", "palm model") in rows and ("tracking", "palm model") not in rows
    startup = {line.split("|")[1].strip(): line for line in tables[1].splitlines()[2:]}
    assert set(startup) == {"auto, cold cache", "auto, warm cache", "openvino, cold cache",
                            "openvino, warm cache", "torch", "litert"}
    runs = {case: line.split("|")[2].strip() for case, line in startup.items()}
    assert runs["auto, cold cache"] == runs["auto, warm cache"] in ("openvino", "litert", "torch")
    assert "Default (auto): perception: " in out and " chosen on this CPU: " in out


@pytest.mark.parametrize("before, after, quiet", [(0.4, 1.2, True), (0.4, 1.5, False),
                                                  (3.0, 0.9, False)])
def test_a_run_is_called_quiet_only_below_the_load_limit(before, after, quiet):
    verdict = quiet_verdict(before, after)
    assert verdict.startswith("quiet") == quiet
    assert ("NOT QUIET" in verdict) != quiet


@pytest.mark.slow
def test_bench_refuses_an_image_without_a_hand(tmp_path, model_paths):
    import cv2
    import numpy as np

    blank = tmp_path / "blank.png"
    cv2.imwrite(str(blank), np.full((480, 640, 3), 90, np.uint8))
    with pytest.raises(ConfigError, match="no hand found"):
        perception.cli(["--frames", "1", "--image", str(blank), "--no-litert"])


@pytest.mark.slow
@pytest.mark.parametrize("preset, expected", [(None, "PASSIVE"), ("ACTIVE", "ACTIVE")])
def test_importing_perception_sets_a_passive_openmp_policy_unless_the_user_chose(preset,
                                                                                expected):
    import os
    import subprocess
    import sys

    env = {k: v for k, v in os.environ.items() if k != "OMP_WAIT_POLICY"}
    if preset:
        env["OMP_WAIT_POLICY"] = preset
    code = "import os, app.perception; print(os.environ['OMP_WAIT_POLICY'])"
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True,
                         text=True, timeout=120, check=True).stdout.split()
    assert out[-1] == expected


def test_bench_refuses_an_unknown_backend_and_names_the_valid_ones():
    with pytest.raises(ConfigError, match="openvino, torch, litert"):
        perception.cli(["--backends", "openvino,onnx"])


def test_bench_int8_needs_the_openvino_models_to_quantize(model_paths):
    with pytest.raises(ConfigError, match="keep openvino in --backends"):
        perception.cli(["--frames", "1", "--backends", "litert", "--int8", "--no-startup",
                        "--model", "lite"])
