"""LeRobotDataset v3.0 on disk: file names and the feature table of our recordings.

The layout is the one ``lerobot`` 0.4 (``lerobot.datasets.utils``) reads:

- ``meta/info.json``: ``codebase_version`` "v3.0", fps, totals, the path templates
  below and ``features`` (dtype, shape, names per column; video info for the camera);
- ``meta/stats.json``: min/max/mean/std/count per feature over the whole dataset;
- ``meta/tasks.parquet``: one row per task, the task text as the (pandas) index and
  ``task_index``;
- ``meta/episodes/chunk-CCC/file-FFF.parquet``: one row per episode (length, tasks, the
  global index range, where its data and video are, its stats as ``stats/KEY/STAT``);
- ``data/chunk-CCC/file-FFF.parquet``: one row per frame;
- ``videos/observation.images.camera/chunk-CCC/file-FFF.mp4``.

We write one file per episode (file index = episode index mod ``CHUNK_SIZE``), which v3
allows (readers follow the chunk/file indices of each episode row) and which keeps every
episode's files separate, so a crash or a discard never touches a saved episode.
"""

from __future__ import annotations

from pathlib import Path

from app.seam.snapshot import STAGES

CODEBASE_VERSION = "v3.0"
CHUNK_SIZE = 1000
INFO_PATH = "meta/info.json"
STATS_PATH = "meta/stats.json"
TASKS_PATH = "meta/tasks.parquet"
EPISODES_PATH = "meta/episodes/chunk-{chunk_index:03d}/file-{file_index:03d}.parquet"
DATA_PATH = "data/chunk-{chunk_index:03d}/file-{file_index:03d}.parquet"
VIDEO_PATH = "videos/{video_key}/chunk-{chunk_index:03d}/file-{file_index:03d}.mp4"
STAGING_DIR = ".staging"
"""Where the episode being recorded lives until it is saved (not part of the dataset)."""

CAMERA_KEY = "observation.images.camera"
STATE_KEY = "observation.state"
ACTION_KEY = "action"
KEYPOINTS_KEY = "observation.hand.keypoints_px"
GESTURE_KEY = "observation.gesture"
TARGET_KEY = "observation.target_R"
LATENCY_KEY = "observation.latency_ms"
CAPTURE_TIME_KEY = "observation.capture_time_s"
SOURCE_FRAME_KEY = "observation.source_frame_index"
SCENE_CAMERA_KEY = "observation.images.scene"
ENV_STATE_KEY = "observation.environment_state"
REWARD_KEY = "next.reward"
SUCCESS_KEY = "next.success"
DONE_KEY = "next.done"
INDEX_KEYS = ("timestamp", "frame_index", "episode_index", "index", "task_index")

LATENCY_NAMES = STAGES
"""Stages of ``observation.latency_ms`` (the pipeline's ``STAGES``), NaN where absent."""


def chunk_file(episode_index: int) -> tuple[int, int]:
    """(chunk_index, file_index) of ``episode_index``'s files."""
    return episode_index // CHUNK_SIZE, episode_index % CHUNK_SIZE


def episode_paths(root: Path, episode_index: int) -> dict[str, Path]:
    """The files of one saved episode: ``data``, ``video`` (the camera), ``meta`` and the
    scene camera's ``scene_video`` (written only with the physics)."""
    c, f = chunk_file(episode_index)
    return {"data": root / DATA_PATH.format(chunk_index=c, file_index=f),
            "video": root / VIDEO_PATH.format(video_key=CAMERA_KEY, chunk_index=c, file_index=f),
            "meta": root / EPISODES_PATH.format(chunk_index=c, file_index=f),
            "scene_video": root / VIDEO_PATH.format(video_key=SCENE_CAMERA_KEY, chunk_index=c,
                                                    file_index=f)}


def video_feature(height: int, width: int, fps: int) -> dict:
    """One H.264 video key's entry in ``features``."""
    return {"dtype": "video", "shape": [height, width, 3],
            "names": ["height", "width", "channels"],
            "info": {"video.height": height, "video.width": width, "video.codec": "h264",
                     "video.pix_fmt": "yuv420p", "video.is_depth_map": False,
                     "video.fps": fps, "video.channels": 3, "has_audio": False}}


def scene_features(object_names: tuple[str, ...], scene_size: tuple[int, int] | None,
                   fps: int) -> dict:
    """The physics scene's keys: object poses, reward / success / done, and the scene
    camera's video when ``scene_size`` (height, width) [px] is given."""
    names = [f"{o}.{c}" for o in object_names for c in ("x", "y", "z", "qw", "qx", "qy", "qz")]
    out = {ENV_STATE_KEY: {"dtype": "float32", "shape": [len(names)], "names": names},
           REWARD_KEY: {"dtype": "float32", "shape": [1], "names": None},
           SUCCESS_KEY: {"dtype": "bool", "shape": [1], "names": None},
           DONE_KEY: {"dtype": "bool", "shape": [1], "names": None}}
    if scene_size is not None:
        out[SCENE_CAMERA_KEY] = video_feature(scene_size[0], scene_size[1], fps)
    return out


def make_features(joint_names: tuple[str, ...], height: int, width: int, fps: int) -> dict:
    """The ``features`` table of ``info.json`` for an arm with ``joint_names``."""
    q_names = [*joint_names, "gripper"]
    n = len(q_names)
    return {
        CAMERA_KEY: video_feature(height, width, fps),
        STATE_KEY: {"dtype": "float32", "shape": [n], "names": q_names},
        ACTION_KEY: {"dtype": "float32", "shape": [n], "names": q_names},
        KEYPOINTS_KEY: {"dtype": "float32", "shape": [21, 2], "names": ["keypoint", "uv"]},
        GESTURE_KEY: {"dtype": "int64", "shape": [1], "names": None},
        TARGET_KEY: {"dtype": "float32", "shape": [3], "names": ["x", "y", "z"]},
        LATENCY_KEY: {"dtype": "float32", "shape": [len(LATENCY_NAMES)],
                      "names": list(LATENCY_NAMES)},
        CAPTURE_TIME_KEY: {"dtype": "float32", "shape": [1], "names": None},
        SOURCE_FRAME_KEY: {"dtype": "int64", "shape": [1], "names": None},
        "timestamp": {"dtype": "float32", "shape": [1], "names": None},
        "frame_index": {"dtype": "int64", "shape": [1], "names": None},
        "episode_index": {"dtype": "int64", "shape": [1], "names": None},
        "index": {"dtype": "int64", "shape": [1], "names": None},
        "task_index": {"dtype": "int64", "shape": [1], "names": None},
    }


def new_info(features: dict, fps: int, robot_type: str, repo_id: str | None) -> dict:
    """An empty dataset's ``info.json``."""
    return {"codebase_version": CODEBASE_VERSION, "robot_type": robot_type,
            "total_episodes": 0, "total_frames": 0, "total_tasks": 0,
            "chunks_size": CHUNK_SIZE, "data_files_size_in_mb": 100,
            "video_files_size_in_mb": 200, "fps": fps, "splits": {},
            "data_path": DATA_PATH, "video_path": VIDEO_PATH, "features": features,
            "handsfree": {"repo_id": repo_id, "gestures": None}}
