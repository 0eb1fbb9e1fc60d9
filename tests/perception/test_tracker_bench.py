"""``handsfree bench perception`` runs and prints the per-stage table (timings not judged)."""

from __future__ import annotations

import pytest

from app.bench import perception
from app.cli import main
from app.errors import ConfigError


@pytest.mark.slow
def test_bench_prints_every_stage_for_both_modes_and_backends(testdata, model_paths, capsys):
    image = testdata / "hands" / perception.DEFAULT_PHOTO
    assert main(["bench", "perception", "--frames", "3", "--warmup", "1",
                 "--image", str(image)]) == 0
    out = capsys.readouterr().out
    lines = [line for line in out.splitlines() if line.startswith("| ")]
    assert "torch median ms" in lines[0] and "litert p95 ms" in lines[0]
    assert "torch / LiteRT" in lines[0]
    rows = {tuple(cell.strip() for cell in line.strip("|").split("|")[:2]) for line in lines[1:]}
    for stage in ("pre-processing", "landmark model", "post-processing", "frame"):
        assert ("tracking", stage) in rows and ("detect", stage) in rows
    # With one hand tracked, tracking mode never needs the palm detector after warm-up.
    assert ("detect", "palm model") in rows and ("tracking", "palm model") not in rows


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
