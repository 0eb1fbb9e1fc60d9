"""What is in a LeRobotDataset v3.0 folder, and whether a reader will find it consistent.

Works on any v3.0 dataset (episodes may share data and video files), not only ours.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq

from app.errors import ConfigError
from app.record import lerobot_layout as L


@dataclass(frozen=True)
class DatasetSummary:
    """episodes, frames, duration [s] (frames / fps), fps [Hz], features (name → (dtype,
    shape)), tasks (text, in task_index order), episode lengths [frames]."""

    root: Path
    episodes: int
    frames: int
    duration_s: float
    fps: float
    features: dict[str, tuple[str, tuple[int, ...]]]
    tasks: tuple[str, ...]
    lengths: tuple[int, ...]
    repo_id: str | None

    def text(self) -> str:
        lines = [f"{self.root}: LeRobotDataset {L.CODEBASE_VERSION}"
                 + (f" ({self.repo_id})" if self.repo_id else ""),
                 f"  episodes  {self.episodes}", f"  frames    {self.frames}",
                 f"  duration  {self.duration_s:.1f} s at {self.fps:g} fps",
                 f"  tasks     {len(self.tasks)}"]
        lines += [f"    {i}: {t}" for i, t in enumerate(self.tasks)]
        if self.lengths:
            lines.append(f"  episode lengths  min {min(self.lengths)}, max {max(self.lengths)} "
                         "frames")
        lines.append("  features")
        width = max((len(k) for k in self.features), default=0)
        lines += [f"    {k:<{width}}  {dt:<8} {list(shape)}"
                  for k, (dt, shape) in self.features.items()]
        return "\n".join(lines)


def read_info(root: Path) -> dict:
    path = Path(root) / L.INFO_PATH
    try:
        return json.loads(path.read_text())
    except FileNotFoundError:
        raise ConfigError(f"{root} is not a LeRobot dataset: {L.INFO_PATH} is missing") from None
    except (OSError, ValueError) as exc:
        raise ConfigError(f"{path} cannot be read: {exc}") from None


def summarize(root: Path) -> DatasetSummary:
    """The summary of the dataset in ``root`` (raises ConfigError when it has no info.json)."""
    root = Path(root)
    info = read_info(root)
    fps = float(info.get("fps", 0))
    tasks = _tasks(root)
    episodes = _episode_rows(root)
    features = {k: (str(v.get("dtype")), tuple(v.get("shape", ())))
                for k, v in info.get("features", {}).items()}
    frames = int(info.get("total_frames", 0))
    return DatasetSummary(root, int(info.get("total_episodes", 0)), frames,
                          frames / fps if fps else 0.0, fps, features,
                          tuple(sorted(tasks, key=lambda name: tasks[name])),
                          tuple(int(r["length"]) for r in episodes),
                          (info.get("handsfree") or {}).get("repo_id"))


def staging_note(root: Path) -> str | None:
    """A note when ``.staging/`` holds an episode being recorded or cut short (readers
    ignore it; opening the folder for recording removes a left-over one)."""
    if (Path(root) / L.STAGING_DIR).exists():
        return (f"{L.STAGING_DIR}/ holds an episode being recorded or cut short; it is not "
                "part of the dataset")
    return None


def check(root: Path) -> list[str]:
    """Problems a reader would meet, in words (empty: consistent)."""
    root = Path(root)
    try:
        info = read_info(root)
    except ConfigError as exc:
        return [str(exc)]
    problems: list[str] = []
    if info.get("codebase_version") != L.CODEBASE_VERSION:
        problems.append(f"codebase_version is {info.get('codebase_version')!r}, not "
                        f"{L.CODEBASE_VERSION!r}")
    for key in ("fps", "features", "total_episodes", "total_frames", "data_path"):
        if key not in info:
            problems.append(f"{L.INFO_PATH} lacks {key!r}")
    if problems:
        return problems
    features = info["features"]
    fps = float(info["fps"])
    try:
        tasks = _tasks(root)
        episodes = _episode_rows(root)
    except (OSError, ValueError, KeyError) as exc:
        return problems + [f"metadata cannot be read: {exc}"]
    if len(tasks) != info.get("total_tasks", len(tasks)):
        problems.append(f"{L.TASKS_PATH} has {len(tasks)} tasks, info.json says "
                        f"{info.get('total_tasks')}")
    if sorted(tasks.values()) != list(range(len(tasks))):
        problems.append("task_index values are not 0..N-1")
    if [int(r["episode_index"]) for r in episodes] != list(range(info["total_episodes"])):
        problems.append(f"meta/episodes lists episodes {[r['episode_index'] for r in episodes]}, "
                        f"info.json says {info['total_episodes']}")
    expected_from = 0
    data_cache: dict[Path, dict] = {}
    for r in episodes:
        problems += _check_episode(root, info, r, expected_from, tasks, fps, data_cache)
        expected_from = int(r["dataset_to_index"])
    if expected_from != info["total_frames"]:
        problems.append(f"episodes cover {expected_from} frames, info.json says "
                        f"{info['total_frames']}")
    stats_path = root / L.STATS_PATH
    if not stats_path.is_file():
        problems.append(f"{L.STATS_PATH} is missing")
    else:
        stats = json.loads(stats_path.read_text())
        missing = [k for k, v in features.items() if v["dtype"] not in ("string",)
                   and k not in stats]
        if missing and episodes:
            problems.append(f"{L.STATS_PATH} lacks {missing}")
    return problems


def _check_episode(root, info, r, expected_from, tasks, fps, cache) -> list[str]:
    ep = int(r["episode_index"])
    where = f"episode {ep}"
    out: list[str] = []
    n = int(r["length"])
    lo, hi = int(r["dataset_from_index"]), int(r["dataset_to_index"])
    if lo != expected_from or hi - lo != n:
        out.append(f"{where}: index range {lo}..{hi} does not follow on from {expected_from} "
                   f"with its length {n}")
    path = root / info["data_path"].format(chunk_index=int(r["data/chunk_index"]),
                                           file_index=int(r["data/file_index"]))
    if not path.is_file():
        return out + [f"{where}: data file {path.relative_to(root)} is missing"]
    if path not in cache:
        cache[path] = pq.read_table(path).to_pydict()
    data = cache[path]
    rows = [i for i, e in enumerate(data.get("episode_index", [])) if e == ep]
    if len(rows) != n:
        return out + [f"{where}: {len(rows)} rows in {path.relative_to(root)}, length says {n}"]
    for key, ft in info["features"].items():
        if ft["dtype"] in ("video", "image"):
            continue
        if key not in data:
            out.append(f"{where}: column {key!r} is missing")
            continue
        shape = np.asarray(data[key][rows[0]]).shape or (1,)
        if list(shape) != list(ft["shape"]):
            out.append(f"{where}: {key!r} has shape {list(shape)}, features say {ft['shape']}")
    col = {k: np.asarray([data[k][i] for i in rows]) for k in
           ("index", "frame_index", "timestamp", "task_index") if k in data}
    if "index" in col and not np.array_equal(col["index"], np.arange(lo, hi)):
        out.append(f"{where}: 'index' is not {lo}..{hi - 1}")
    if "frame_index" in col and not np.array_equal(col["frame_index"], np.arange(n)):
        out.append(f"{where}: 'frame_index' is not 0..{n - 1}")
    if "timestamp" in col and n > 1 and not np.all(np.diff(col["timestamp"]) > 0):
        out.append(f"{where}: timestamps do not increase")
    if "task_index" in col and not set(col["task_index"].tolist()) <= set(tasks.values()):
        out.append(f"{where}: task_index not in {L.TASKS_PATH}")
    for key, ft in info["features"].items():
        if ft["dtype"] == "video":
            out += _check_video(root, info, r, key, ft, n, fps, where)
    return out


def _check_video(root, info, r, key, ft, n, fps, where) -> list[str]:
    import av

    prefix = f"videos/{key}"
    path = root / info["video_path"].format(video_key=key,
                                            chunk_index=int(r[f"{prefix}/chunk_index"]),
                                            file_index=int(r[f"{prefix}/file_index"]))
    if not path.is_file():
        return [f"{where}: video {path.relative_to(root)} is missing"]
    t0, t1 = float(r[f"{prefix}/from_timestamp"]), float(r[f"{prefix}/to_timestamp"])
    try:
        with av.open(str(path)) as c:
            s = c.streams.video[0]
            size = [s.height, s.width, 3]
            last = max((f.time for f in c.decode(s) if f.time is not None), default=-1.0)
    except av.FFmpegError as exc:
        return [f"{where}: video {path.relative_to(root)} cannot be decoded ({exc})"]
    out = []
    if size != list(ft["shape"]):
        out.append(f"{where}: video is {size}, features say {ft['shape']}")
    if last + 0.5 / fps < t0 + (n - 1) / fps:
        out.append(f"{where}: video ends at {last:.3f} s, the episode needs "
                   f"{t0 + (n - 1) / fps:.3f} s")
    if abs((t1 - t0) - n / fps) > 1.0 / fps:
        out.append(f"{where}: video span {t1 - t0:.3f} s for {n} frames at {fps:g} fps")
    return out


def _tasks(root: Path) -> dict[str, int]:
    path = root / L.TASKS_PATH
    if not path.is_file():
        return {}
    t = pq.read_table(path).to_pydict()
    return dict(zip(t["task"], t["task_index"]))


def _episode_rows(root: Path) -> list[dict]:
    rows: list[dict] = []
    for path in sorted((root / "meta" / "episodes").glob("chunk-*/file-*.parquet")):
        cols = [c for c in pq.read_schema(path).names if not c.startswith("stats/")]
        t = pq.read_table(path, columns=cols).to_pylist()
        rows += t
    return sorted(rows, key=lambda r: int(r["episode_index"]))
