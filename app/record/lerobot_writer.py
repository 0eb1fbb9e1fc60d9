"""Writes episodes into a LeRobotDataset v3.0 folder (see :mod:`app.record.lerobot_layout`).

An episode is built in ``DIR/.staging/`` (video encoded as frames arrive, rows kept in
memory) and moved into the dataset only on :meth:`LeRobotWriter.save`: its data, video and
episode-row files first, ``meta/info.json`` last. ``info.json`` is the commit: on opening, a
folder's files of episodes past ``total_episodes`` (a save cut short) and the staging folder
(an episode cut short) are removed. So a crash loses at most the episode in progress, and
:meth:`LeRobotWriter.discard` leaves no trace (nothing outside the staging folder was
touched). Only what the writer itself writes is ever removed: the staging folder's three
files (:data:`app.record.dataset_folder.STAGED_FILES`) and dataset files named as it names them; a folder that holds
anything else there is refused at opening, never cleaned. A failed save (a full disk, a
task the files cannot hold) drops the episode like :meth:`LeRobotWriter.discard` and
raises; the episodes saved before stay readable and the next episode can begin. Not
thread-safe: one thread (the recorder's writer thread) drives it.
"""

from __future__ import annotations

import json
import logging
import os
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

from app.errors import ConfigError, InvalidInputError
from app.record import dataset_folder as F
from app.record import lerobot_layout as L
from app.record import stats as S
from app.record.sample import GESTURE_NAMES, RecordSample
from app.record.video import VideoTrack

_log = logging.getLogger(__name__)


@dataclass(frozen=True)
class SavedEpisode:
    """What :meth:`LeRobotWriter.save` wrote: index, frames, duration [s], task."""

    episode_index: int
    frames: int
    duration_s: float
    task: str


class _Episode:
    """The episode in progress: rows in memory, the videos in the staging folder."""

    def __init__(self, staging: Path, task: str, index: int) -> None:
        self.staging, self.task, self.index = staging, task, index
        self.rows: list[RecordSample] = []
        self.video: VideoTrack | None = None
        self.scene_video: VideoTrack | None = None


class LeRobotWriter:
    """One dataset folder, opened to append episodes.

    root: the dataset folder (created when missing).
    fps: the frame rate written into ``info.json`` and the videos [Hz]; an existing
        dataset must have the same.
    repo_id: the name the dataset will have on a hub (``--dataset-repo-id``), kept in
        ``info.json``.
    """

    def __init__(self, root: Path, fps: int = 30, repo_id: str | None = None,
                 robot_type: str = "sawyer") -> None:
        self.root = Path(root)
        self.fps = int(fps)
        self.repo_id = repo_id
        self.robot_type = robot_type
        self._episode: _Episode | None = None
        if self.root.exists() and not self.root.is_dir():
            raise ConfigError(f"--dataset {self.root} is a file, not a folder; choose a new "
                              "or empty folder, or an existing LeRobot dataset")
        try:
            self.root.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise ConfigError(f"--dataset {self.root} cannot be created ({exc.strerror}); "
                              "choose a folder you may write") from None
        F.check_staging(self.root)
        self.info = self._load_info()
        self._recover()
        self._tasks = self._load_tasks()
        stats_path = self.root / L.STATS_PATH
        self._stats = (S.from_json(json.loads(stats_path.read_text()))
                       if stats_path.is_file() else None)

    # -- state ---------------------------------------------------------------------------
    @property
    def total_episodes(self) -> int:
        return 0 if self.info is None else int(self.info["total_episodes"])

    @property
    def total_frames(self) -> int:
        return 0 if self.info is None else int(self.info["total_frames"])

    @property
    def recording(self) -> bool:
        return self._episode is not None

    def check_space(self) -> None:
        """Raise RecordingError saying so when the dataset's disk has too little room for
        an episode."""
        F.check_space(self.root)

    # -- episodes ------------------------------------------------------------------------
    def begin(self, task: str) -> int:
        """Start an episode of ``task`` (a non-empty sentence); returns its index."""
        task = " ".join(str(task).split())
        if not task:
            raise InvalidInputError("an episode needs a task: say in words what is demonstrated")
        if self._episode is not None:
            raise InvalidInputError("an episode is already being recorded; stop or discard it")
        staging = self.root / L.STAGING_DIR
        F.clear_staging(self.root)
        staging.mkdir(parents=True, exist_ok=True)
        self._episode = _Episode(staging, task, self.total_episodes)
        return self._episode.index

    def add(self, sample: RecordSample) -> None:
        """Append one frame to the episode in progress."""
        ep = self._episode
        if ep is None:
            raise InvalidInputError("no episode is being recorded; start one first")
        image = sample.image_bgr
        scene = sample.scene
        if ep.video is None:
            self._check_compatible(sample)
            h, w = image.shape[:2]
            ep.video = VideoTrack(ep.staging / "video.mp4", w, h, self.fps)
            features = self.info["features"] if self.info is not None else {}
            if L.SCENE_CAMERA_KEY in features:
                sh, sw = features[L.SCENE_CAMERA_KEY]["shape"][:2]
                ep.scene_video = VideoTrack(ep.staging / "scene.mp4", sw, sh, self.fps)
        assert self.info is not None
        if (scene is None) == (L.ENV_STATE_KEY in self.info["features"]):
            raise InvalidInputError("every frame of a dataset must carry the physics scene, "
                                    "or none")
        ep.video.add(image)
        if ep.scene_video is not None:
            if scene is None or scene.image_rgb is None:
                raise InvalidInputError("this episode records the scene camera: a frame "
                                        "without its image cannot be added")
            ep.scene_video.add(np.ascontiguousarray(scene.image_rgb[:, :, ::-1]))
        ep.rows.append(replace_image(sample))

    def discard(self) -> None:
        """Drop the episode in progress; the dataset is as before it began. Never raises
        (it is also the failure path): a video that will not close is only logged."""
        ep, self._episode = self._episode, None
        if ep is None:
            return
        for track in (ep.video, ep.scene_video):
            if track is None:
                continue
            try:
                track.close()
            except Exception as exc:  # noqa: BLE001 - the episode is dropped anyway
                _log.warning("dropping episode %d: its video did not close: %s: %s",
                             ep.index, type(exc).__name__, exc)
        try:
            F.clear_staging(self.root)
        except OSError as exc:
            _log.warning("dropping episode %d: staging not removed: %s", ep.index, exc)

    def save(self) -> SavedEpisode | None:
        """Write the episode in progress into the dataset (None when it has no frames,
        which is then dropped)."""
        ep = self._episode
        if ep is None or not ep.rows:
            self.discard()
            return None
        try:
            return self._save(ep)
        except BaseException:
            self.discard()
            raise

    def _save(self, ep: _Episode) -> SavedEpisode:
        assert ep.video is not None
        tracks = [t for t in (ep.video, ep.scene_video) if t is not None]
        with_scene = ep.scene_video is not None
        for track in tracks:
            track.close()
        task_index = self._tasks.get(ep.task, len(self._tasks))
        table, ep_stats = self._episode_table(ep, task_index)
        paths = L.episode_paths(self.root, ep.index)
        pq.write_table(table, ep.staging / "data.parquet")
        n = len(ep.rows)
        meta = self._episode_row(ep, n, ep_stats)
        pq.write_table(meta, ep.staging / "meta.parquet")
        files = [("data", "data.parquet"), ("video", "video.mp4"), ("meta", "meta.parquet")]
        if with_scene:
            files.insert(2, ("scene_video", "scene.mp4"))
        for key, name in files:
            paths[key].parent.mkdir(parents=True, exist_ok=True)
            F.fsync_file(ep.staging / name)  # on disk before info.json can name it
            os.replace(ep.staging / name, paths[key])
        tasks = dict(self._tasks)
        tasks.setdefault(ep.task, task_index)
        self._write_tasks(tasks)
        stats = {k: S.merge(None if self._stats is None else self._stats.get(k), v)
                 for k, v in ep_stats.items()}
        F.write_json_atomic(self.root / L.STATS_PATH, S.to_json(stats))
        if self.info is None:
            raise InvalidInputError("the episode has no frames, so the dataset has no info "
                                    "yet; record some frames first")
        info = dict(self.info)
        info["total_episodes"] = ep.index + 1
        info["total_frames"] = self.total_frames + n
        info["total_tasks"] = len(tasks)
        info["splits"] = {"train": f"0:{ep.index + 1}"}
        F.write_json_atomic(self.root / L.INFO_PATH, info)  # the commit point
        self.info, self._tasks, self._stats = info, tasks, stats
        self._episode = None
        F.clear_staging(self.root)
        return SavedEpisode(ep.index, n, n / self.fps, ep.task)

    # -- building tables -----------------------------------------------------------------
    def _episode_table(self, ep: _Episode, task_index: int):
        rows = ep.rows
        n = len(rows)
        t0 = rows[0].t_s
        first_index = self.total_frames
        cols: dict[str, np.ndarray] = {
            L.STATE_KEY: np.stack([r.state_q for r in rows]).astype(np.float32),
            L.ACTION_KEY: np.stack([r.action_q for r in rows]).astype(np.float32),
            L.KEYPOINTS_KEY: np.stack([r.keypoints_px for r in rows]).astype(np.float32),
            L.GESTURE_KEY: np.array([r.gesture_id for r in rows], np.int64),
            L.TARGET_KEY: np.stack([r.target_R for r in rows]).astype(np.float32),
            L.LATENCY_KEY: np.array([[r.latencies_ms.get(s, np.nan) for s in L.LATENCY_NAMES]
                                     for r in rows], np.float32),
            L.CAPTURE_TIME_KEY: np.array([r.t_s - t0 for r in rows], np.float32),
            L.SOURCE_FRAME_KEY: np.array([r.frame_index for r in rows], np.int64),
            "timestamp": (np.arange(n) / self.fps).astype(np.float32),
            "frame_index": np.arange(n, dtype=np.int64),
            "episode_index": np.full(n, ep.index, np.int64),
            "index": np.arange(first_index, first_index + n, dtype=np.int64),
            "task_index": np.full(n, task_index, np.int64),
        }
        if rows[0].scene is not None:
            scenes = [r.scene for r in rows if r.scene is not None]
            done = np.zeros(n, bool)
            done[-1] = True                         # the episode ends after its last frame
            cols[L.ENV_STATE_KEY] = np.stack([c.environment_state for c in scenes]
                                             ).astype(np.float32)
            cols[L.REWARD_KEY] = np.array([c.reward for c in scenes], np.float32)
            cols[L.SUCCESS_KEY] = np.array([c.success for c in scenes], bool)
            cols[L.DONE_KEY] = done
        arrays = {k: _arrow_column(v) for k, v in cols.items()}
        ep_stats = {k: S.vector_stats(v if v.ndim > 1 else v[:, None]) for k, v in cols.items()}
        assert ep.video is not None
        ep_stats[L.CAMERA_KEY] = ep.video.stats(n)
        if ep.scene_video is not None:
            ep_stats[L.SCENE_CAMERA_KEY] = ep.scene_video.stats(n)
        return pa.table(arrays), ep_stats

    def _episode_row(self, ep: _Episode, n: int, ep_stats: dict) -> pa.Table:
        c, f = L.chunk_file(ep.index)
        row: dict[str, list] = {
            "episode_index": [ep.index], "tasks": [[ep.task]], "length": [n],
            "data/chunk_index": [c], "data/file_index": [f],
            "dataset_from_index": [self.total_frames],
            "dataset_to_index": [self.total_frames + n],
        }
        keys = [L.CAMERA_KEY] + ([L.SCENE_CAMERA_KEY] if ep.scene_video is not None else [])
        for key in keys:
            video = f"videos/{key}"
            row.update({f"{video}/chunk_index": [c], f"{video}/file_index": [f],
                        f"{video}/from_timestamp": [0.0],
                        f"{video}/to_timestamp": [n / self.fps]})
        row.update({"meta/episodes/chunk_index": [c], "meta/episodes/file_index": [f]})
        for key, st in ep_stats.items():
            for name, value in st.items():
                row[f"stats/{key}/{name}"] = [np.asarray(value).tolist()]
        return pa.table(row)

    # -- opening -------------------------------------------------------------------------
    def _load_info(self) -> dict | None:
        path = self.root / L.INFO_PATH
        if not path.is_file():
            if any(p.name != L.STAGING_DIR for p in self.root.iterdir()):
                raise ConfigError(f"{self.root} is not empty and holds no LeRobot dataset "
                                  f"({L.INFO_PATH} missing); choose an empty or new folder")
            return None
        try:
            info = json.loads(path.read_text())
        except (OSError, ValueError) as exc:
            raise ConfigError(f"{path} cannot be read ({exc}); choose another folder") from None
        if info.get("codebase_version") != L.CODEBASE_VERSION:
            raise ConfigError(f"{self.root} is a LeRobot dataset of version "
                              f"{info.get('codebase_version')!r}; we append to "
                              f"{L.CODEBASE_VERSION} only (choose a new folder)")
        if int(info.get("fps", -1)) != self.fps:
            raise ConfigError(f"{self.root} was recorded at {info.get('fps')} fps, not "
                              f"{self.fps}; record at that rate or choose a new folder")
        return info

    def _recover(self) -> None:
        """Remove what a crash left: the staging folder's files and the files of
        uncommitted episodes (only names the writer gives its files)."""
        F.clear_staging(self.root)
        keep = self.total_episodes
        for pattern in ("data/chunk-*/file-*.parquet", "videos/*/chunk-*/file-*.mp4",
                        "meta/episodes/chunk-*/file-*.parquet"):
            for path in self.root.glob(pattern):
                if not F.numbered(path):
                    continue
                chunk = int(path.parent.name.split("-")[1])
                file = int(path.stem.split("-")[1])
                if chunk * L.CHUNK_SIZE + file >= keep:
                    path.unlink()

    def _check_compatible(self, sample: RecordSample) -> None:
        h, w = sample.image_bgr.shape[:2]
        features = L.make_features(sample.joint_names, h, w, self.fps)
        scene = sample.scene
        if scene is not None:
            size = None if scene.image_rgb is None else scene.image_rgb.shape[:2]
            features.update(L.scene_features(scene.object_names, size, self.fps))
        if self.info is None:
            self.info = L.new_info(features, self.fps, self.robot_type, self.repo_id)
            self.info["handsfree"]["gestures"] = list(GESTURE_NAMES)
            return
        have = self.info["features"]
        if set(have) != set(features):
            self.discard()
            raise ConfigError(f"{self.root} holds the keys {sorted(set(have) - set(features))} "
                              f"this recording lacks, or lacks {sorted(set(features) - set(have))}"
                              " (a physics scene's episodes and plain ones do not mix): choose "
                              "a new folder")
        for key in (L.CAMERA_KEY, L.STATE_KEY, L.ENV_STATE_KEY, L.SCENE_CAMERA_KEY):
            if key not in features:
                continue
            if have.get(key, {}).get("shape") != features[key]["shape"] or \
                    have.get(key, {}).get("names") != features[key]["names"]:
                self.discard()
                raise ConfigError(f"{self.root} holds {key} of shape {have.get(key, {}).get('shape')}"
                                  f" ({have.get(key, {}).get('names')}); this recording has "
                                  f"{features[key]['shape']}: choose a new folder")

    def _load_tasks(self) -> dict[str, int]:
        path = self.root / L.TASKS_PATH
        if not path.is_file():
            return {}
        table = pq.read_table(path)
        return dict(zip(table.column("task").to_pylist(),
                        table.column("task_index").to_pylist()))

    def _write_tasks(self, tasks: dict[str, int]) -> None:
        """``meta/tasks.parquet`` with the task text as the pandas index, as LeRobot reads it."""
        names = sorted(tasks, key=lambda name: tasks[name])
        pandas_meta = {"index_columns": ["task"], "column_indexes": [],
                       "columns": [{"name": "task_index", "field_name": "task_index",
                                    "pandas_type": "int64", "numpy_type": "int64",
                                    "metadata": None},
                                   {"name": "task", "field_name": "task",
                                    "pandas_type": "unicode", "numpy_type": "object",
                                    "metadata": None}],
                       "creator": {"library": "pyarrow", "version": pa.__version__},
                       "pandas_version": "2.2.0"}
        table = pa.table({"task_index": pa.array([tasks[t] for t in names], pa.int64()),
                          "task": pa.array(names, pa.string())})
        table = table.replace_schema_metadata({"pandas": json.dumps(pandas_meta)})
        path = self.root / L.TASKS_PATH
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp = path.with_suffix(".tmp")
        pq.write_table(table, tmp)
        os.replace(tmp, path)


def replace_image(sample: RecordSample) -> RecordSample:
    """The sample without its image (kept in the video only), so rows stay small."""
    return replace(sample, image_bgr=np.zeros((0, 0, 3), np.uint8), hud=None)


def _arrow_column(values: np.ndarray) -> pa.Array:
    """Scalars stay scalars; (N, k) become list<float>; (N, a, b) list<list<float>>."""
    if values.ndim == 1:
        return pa.array(values)
    return pa.array(values.tolist(), type=_list_type(values.dtype, values.ndim - 1))


def _list_type(dtype: np.dtype, depth: int) -> pa.DataType:
    t = pa.from_numpy_dtype(dtype)
    for _ in range(depth):
        t = pa.list_(t)
    return t
