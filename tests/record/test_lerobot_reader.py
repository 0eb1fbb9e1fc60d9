"""LeRobot's own ``LeRobotDataset`` reads what we write, where it can be imported.

It needs torchvision (and torchcodec or torchvision's video reader) matching the installed
torch; their PyPI wheels do not load beside the CPU torch 2.13 of this project's machines,
so here this test skips and says why (the readers of ``readers.py`` cover the same ground
with ``datasets``, pandas and PyAV). On a machine with a working lerobot stack it runs.
"""

from __future__ import annotations

import numpy as np
import pytest
from readers import psnr_db
from test_lerobot_writer import JOINTS, _images, _record

from app.record import LeRobotWriter


def _lerobot_dataset_class():
    errors = []
    for module in ("lerobot.datasets.lerobot_dataset", "ledataset.datasets.lerobot_dataset"):
        try:
            return __import__(module, fromlist=["LeRobotDataset"]).LeRobotDataset
        except Exception as exc:  # noqa: BLE001 - any failure to import means: skip
            errors.append(f"{module}: {type(exc).__name__}: {str(exc)[:120]}")
    pytest.skip("LeRobotDataset cannot be imported here (" + "; ".join(errors) + ")")


def test_lerobot_reads_our_dataset(tmp_path, testdata, monkeypatch):
    LeRobotDataset = _lerobot_dataset_class()
    monkeypatch.setenv("HF_HUB_OFFLINE", "1")
    root = tmp_path / "ds"
    images = _images(testdata, 10)
    writer = LeRobotWriter(root, fps=30, repo_id="local/handsfree")
    _record(writer, images[:6], "pick the cube")
    _record(writer, images[6:], "place the cube")

    ds = LeRobotDataset("local/handsfree", root=root)
    assert len(ds) == 10 and ds.num_episodes == 2 and ds.fps == 30
    assert ds.features["observation.state"]["names"] == [*JOINTS, "gripper"]
    last_t = {}
    for i in range(len(ds)):
        item = ds[i]
        ep, t = int(item["episode_index"]), float(item["timestamp"])
        assert t > last_t.get(ep, -1.0)
        last_t[ep] = t
        assert tuple(item["observation.state"].shape) == (8,)
        assert tuple(item["observation.hand.keypoints_px"].shape) == (21, 2)
        frame = item["observation.images.camera"].numpy()  # (3, H, W) RGB in [0, 1]
        bgr = (np.transpose(frame, (1, 2, 0))[:, :, ::-1] * 255).round().astype(np.uint8)
        assert psnr_db(bgr, images[i]) > 30.0
        assert item["task"] == ("pick the cube" if ep == 0 else "place the cube")
