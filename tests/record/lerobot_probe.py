"""Read a dataset with LeRobot's own ``LeRobotDataset``; run in the side environment.

    python lerobot_probe.py --import-only
    python lerobot_probe.py ROOT REPO_ID OUT.npz [KEY ...]

Writes what LeRobot returned, for the test to compare with what the app recorded: every
item (camera frame as uint8 RGB, state, action, indices, task), the frames a forked
two-worker DataLoader returned (as sha256 of their bytes, in the loader's order) and, with
``delta_timestamps``, each item's window of past frames and states and their padding.
Each further KEY (any feature, video or not) is written as ``key:KEY``, every item's value
stacked (a video key's frames as uint8 RGB), and ``OUT.npz.json``'s ``keys`` holds the
shape and dtype LeRobot returned it with, per item (a shape or dtype that varies is
written as a list of them).

torchvision 0.28.0 from the index is a CUDA build whose ``_C.so`` does not load beside CPU
torch, and its import then registers fake kernels for ``torchvision::nms`` and
``torchvision::qnms``, ops that do not exist without it: defining the two schemas (no
kernels) first lets it import. LeRobot needs only its transforms' names.
"""

from __future__ import annotations

import hashlib
import json
import sys

import numpy as np
import torch

CAMERA = "observation.images.camera"


def define_torchvision_schemas() -> None:
    lib = torch.library.Library("torchvision", "DEF")
    lib.define("nms(Tensor dets, Tensor scores, float iou_threshold) -> Tensor")
    lib.define("qnms(Tensor dets, Tensor scores, float iou_threshold) -> Tensor")
    define_torchvision_schemas.keep = lib  # type: ignore[attr-defined]  # alive while we run


def dataset_class():
    define_torchvision_schemas()
    import torchvision  # noqa: F401  (after the schemas; LeRobot imports it too)
    from ledataset.datasets.lerobot_dataset import LeRobotDataset

    return LeRobotDataset


def rgb_uint8(chw: torch.Tensor) -> np.ndarray:
    """LeRobot's (…, 3, H, W) float frame in [0, 1] as (…, H, W, 3) uint8."""
    x = chw.numpy()
    return np.moveaxis(np.round(x * 255.0), -3, -1).astype(np.uint8)


def digest(frame: np.ndarray) -> str:
    return hashlib.sha256(np.ascontiguousarray(frame).tobytes()).hexdigest()


def checked_keys(ds, items: list[dict], keys: list[str]) -> tuple[dict, dict]:
    """(arrays ``key:KEY``, {KEY: {"shape": …, "dtype": …}}) of ``keys`` in ``items``."""
    arrays, seen = {}, {}
    for key in keys:
        if key not in ds.features:
            raise SystemExit(f"{key!r} is not a feature LeRobot read: {sorted(ds.features)}")
        values = [it[key] for it in items]
        shapes = sorted({tuple(v.shape) for v in values})
        dtypes = sorted({str(v.dtype).removeprefix("torch.") for v in values})
        seen[key] = {"shape": list(shapes[0]) if len(shapes) == 1 else shapes,
                     "dtype": dtypes[0] if len(dtypes) == 1 else dtypes}
        if key in ds.meta.video_keys:
            arrays[f"key:{key}"] = np.stack([rgb_uint8(v) for v in values])
        else:
            arrays[f"key:{key}"] = np.stack([v.numpy() for v in values])
    return arrays, seen


def main(root: str, repo_id: str, out: str, *keys: str) -> None:
    LeRobotDataset = dataset_class()
    from ledataset.datasets import video_utils

    ds = LeRobotDataset(repo_id, root=root)
    items = [ds[i] for i in range(len(ds))]
    result = {
        "frames": np.stack([rgb_uint8(it[CAMERA]) for it in items]),
        "state": np.stack([it["observation.state"].numpy() for it in items]),
        "action": np.stack([it["action"].numpy() for it in items]),
        "keypoints": np.stack([it["observation.hand.keypoints_px"].numpy() for it in items]),
        "index": np.array([int(it["index"]) for it in items]),
        "episode_index": np.array([int(it["episode_index"]) for it in items]),
        "frame_index": np.array([int(it["frame_index"]) for it in items]),
        "timestamp": np.array([float(it["timestamp"]) for it in items]),
    }
    meta = {"len": len(ds), "num_episodes": ds.num_episodes, "fps": ds.fps,
            "state_names": ds.features["observation.state"]["names"],
            "tasks": [it["task"] for it in items]}
    arrays, meta["keys"] = checked_keys(ds, items, list(keys))
    result.update(arrays)

    # Forked workers inherit the parent's open decoders, which then fail
    # (huggingface/lerobot#2488): start them with an empty cache.
    video_utils._default_decoder_cache.clear()
    loader = torch.utils.data.DataLoader(ds, batch_size=4, num_workers=2, shuffle=True,
                                         generator=torch.Generator().manual_seed(0))
    order, hashes = [], []
    for batch in loader:
        order += [int(i) for i in batch["index"]]
        hashes += [digest(f) for f in rgb_uint8(batch[CAMERA])]
    meta["loader_index"], meta["loader_sha256"] = order, hashes

    dt = 1.0 / ds.fps
    windowed = LeRobotDataset(repo_id, root=root, delta_timestamps={
        CAMERA: [-dt, 0.0], "observation.state": [-2 * dt, -dt, 0.0]})
    windows = [windowed[i] for i in range(len(windowed))]
    meta["window_sha256"] = [[digest(f) for f in rgb_uint8(w[CAMERA])] for w in windows]
    result["window_state"] = np.stack([w["observation.state"].numpy() for w in windows])
    result["window_state_pad"] = np.stack([w["observation.state_is_pad"].numpy()
                                           for w in windows])
    result["window_camera_pad"] = np.stack([w[f"{CAMERA}_is_pad"].numpy() for w in windows])
    np.savez(out, **result)
    with open(out + ".json", "w") as f:
        json.dump(meta, f)


if __name__ == "__main__":
    if sys.argv[1:] == ["--import-only"]:
        dataset_class()
    else:
        main(*sys.argv[1:])
