"""Independent readers of what we write: Hugging Face ``datasets`` (the loader LeRobot's
``LeRobotDataset`` reads its parquet through), pandas, PyAV; and helpers for the tests.

(A plain module, not a conftest: this folder is no package.)
"""

from __future__ import annotations

import json
from pathlib import Path

import av
import numpy as np


def load_frames(root: Path):
    """All frames of a dataset the way LeRobot 0.4 loads them: ``datasets.Dataset.from_parquet``
    over ``data/*/*.parquet`` with the Hugging Face features that info.json's features map
    to (shape (1,) → Value, (k,) → Sequence of length k, (a, b) → Array2D; videos apart),
    so a column that does not cast to its declared feature fails here as it would there."""
    import datasets

    hf = {}
    for key, ft in info(root)["features"].items():
        shape = tuple(ft["shape"])
        if ft["dtype"] == "video":
            continue
        if shape == (1,):
            hf[key] = datasets.Value(ft["dtype"])
        elif len(shape) == 1:
            hf[key] = datasets.Sequence(datasets.Value(ft["dtype"]), length=shape[0])
        else:
            hf[key] = datasets.Array2D(shape=shape, dtype=ft["dtype"])
    files = sorted(str(p) for p in (root / "data").glob("*/*.parquet"))
    return datasets.Dataset.from_parquet(files, features=datasets.Features(hf))


def load_episodes(root: Path):
    import pandas as pd

    files = sorted((root / "meta" / "episodes").glob("chunk-*/file-*.parquet"))
    return pd.concat([pd.read_parquet(f) for f in files], ignore_index=True)


def load_tasks(root: Path):
    import pandas as pd

    return pd.read_parquet(root / "meta" / "tasks.parquet")


def info(root: Path) -> dict:
    return json.loads((root / "meta" / "info.json").read_text())


def decode_at(video: Path, timestamps_s: list[float]) -> list[np.ndarray]:
    """BGR frames of ``video`` shown at ``timestamps_s`` [s] (nearest frame, 1 ms tolerance)."""
    with av.open(str(video)) as container:
        stream = container.streams.video[0]
        frames = [(float(f.pts * stream.time_base), f.to_ndarray(format="bgr24"))
                  for f in container.decode(stream)]
    out = []
    for t in timestamps_s:
        ts, image = min(frames, key=lambda f: abs(f[0] - t))
        assert abs(ts - t) < 1e-3, f"no frame at {t} s in {video} (nearest {ts} s)"
        out.append(image)
    return out


def assert_video_matches_pyav(root: Path, episodes, key: str, frames: np.ndarray,
                              episode_index: np.ndarray, timestamps_s: np.ndarray) -> None:
    """Every frame a reader returned for video ``key`` (``frames[i]``, RGB, of item ``i``
    with ``episode_index[i]`` and ``timestamps_s[i]``) equals PyAV's decode of that
    episode's video file at the same time (``episodes``: the meta/episodes rows)."""
    for _, row in episodes.iterrows():
        ep = int(row["episode_index"])
        video = root / "videos" / key / (
            f"chunk-{int(row[f'videos/{key}/chunk_index']):03d}/"
            f"file-{int(row[f'videos/{key}/file_index']):03d}.mp4")
        rows = np.flatnonzero(episode_index == ep)
        times = [float(row[f"videos/{key}/from_timestamp"]) + timestamps_s[i] for i in rows]
        for i, bgr in zip(rows, decode_at(video, times)):
            np.testing.assert_array_equal(frames[i], bgr[:, :, ::-1],
                                          err_msg=f"{key}, episode {ep}, item {i}")


def psnr_db(a: np.ndarray, b: np.ndarray) -> float:
    mse = np.mean((a.astype(np.float64) - b.astype(np.float64)) ** 2)
    return float("inf") if mse == 0 else 10 * np.log10(255.0**2 / mse)
