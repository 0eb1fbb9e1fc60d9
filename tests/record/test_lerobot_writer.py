"""The LeRobot v3 writer, read back with independent readers (datasets, pandas, PyAV)."""

from __future__ import annotations

import json
import warnings
from pathlib import Path

import cv2
import numpy as np
import pytest
from readers import decode_at, info, load_episodes, load_frames, load_tasks, psnr_db

from app.errors import ConfigError, InvalidInputError
from app.record import LeRobotWriter, RecordSample
from app.types import Gesture

JOINTS = tuple(f"right_j{i}" for i in range(7))


def _images(testdata: Path, n: int) -> list[np.ndarray]:
    photo = cv2.imread(str(sorted((testdata / "hands").glob("*.jpg"))[0]))
    photo = cv2.resize(photo, (400, 300))
    return [np.ascontiguousarray(np.roll(photo, 3 * i, axis=1)[:240, :320]) for i in range(n)]


def _sample(i: int, image: np.ndarray, t0: float = 100.0) -> RecordSample:
    q = np.linspace(-1, 1, 7).astype(np.float32) + 0.01 * i
    return RecordSample(
        t_s=t0 + i / 30 + 0.002 * (i % 3), frame_index=i, image_bgr=image, joint_names=JOINTS,
        state_q=np.append(q, 0.0).astype(np.float32),
        action_q=np.append(q + 0.001, 1.0 if i % 2 else 0.0).astype(np.float32),
        keypoints_px=np.full((21, 2), np.nan, np.float32) if i == 0 else
        np.arange(42, dtype=np.float32).reshape(21, 2) + i,
        gesture=Gesture.INDEX if i % 2 else Gesture.OPEN,
        target_R=np.array([0.5, 0.1 * i, 0.2], np.float32), tool_R=np.zeros(3, np.float32),
        latencies_ms={"capture": 1.0, "perception": 20.0 + i})


def _record(writer: LeRobotWriter, images, task: str, t0: float = 100.0):
    writer.begin(task)
    for i, image in enumerate(images):
        writer.add(_sample(i, image, t0))
    return writer.save()


@pytest.mark.slow
def test_episodes_read_back_with_continuous_indices_and_matching_video(tmp_path, testdata):
    root = tmp_path / "ds"
    images = _images(testdata, 12)
    writer = LeRobotWriter(root, fps=30, repo_id="me/demo")
    assert _record(writer, images[:7], "pick the cube").frames == 7
    # appending from a new writer (a new session) keeps the indices continuous
    writer = LeRobotWriter(root, fps=30)
    saved = _record(writer, images[7:], "place the cube")
    assert saved.episode_index == 1 and saved.frames == 5

    meta = info(root)
    assert meta["codebase_version"] == "v3.0" and meta["fps"] == 30
    assert meta["total_episodes"] == 2 and meta["total_frames"] == 12 and meta["total_tasks"] == 2
    feats = meta["features"]
    assert feats["observation.state"]["shape"] == [8]
    assert feats["observation.state"]["names"] == [*JOINTS, "gripper"]
    assert feats["observation.images.camera"]["dtype"] == "video"
    assert feats["observation.images.camera"]["shape"] == [240, 320, 3]
    assert feats["observation.hand.keypoints_px"]["shape"] == [21, 2]

    frames = load_frames(root)
    assert len(frames) == 12
    assert frames["index"] == list(range(12))
    assert frames["episode_index"] == [0] * 7 + [1] * 5
    assert frames["frame_index"] == list(range(7)) + list(range(5))
    tasks = load_tasks(root)
    assert tasks.loc["pick the cube"].task_index == 0 and tasks.loc["place the cube"].task_index == 1
    assert frames["task_index"] == [0] * 7 + [1] * 5

    episodes = load_episodes(root)
    assert list(episodes["length"]) == [7, 5]
    assert list(episodes["dataset_from_index"]) == [0, 7]
    assert list(episodes["dataset_to_index"]) == [7, 12]
    assert list(episodes["tasks"].map(list)) == [["pick the cube"], ["place the cube"]]

    for ep, chunk in ((0, images[:7]), (1, images[7:])):
        rows = frames.filter(lambda r, ep=ep: r["episode_index"] == ep)
        ts = np.array(rows["timestamp"])
        assert np.all(np.diff(ts) > 0)
        state = np.array(rows["observation.state"], np.float32)
        assert state.shape == (len(chunk), 8)
        np.testing.assert_allclose(state[:, :7], [_sample(i, chunk[i]).state_q[:7]
                                                  for i in range(len(chunk))], atol=1e-6)
        action = np.array(rows["action"], np.float32)
        assert list(action[:, 7]) == [float(i % 2) for i in range(len(chunk))]
        kp = np.array(rows["observation.hand.keypoints_px"], np.float32)
        assert kp.shape == (len(chunk), 21, 2) and np.isnan(kp[0]).all()
        ep_row = episodes.iloc[ep]
        video = root / (f"videos/observation.images.camera/chunk-"
                        f"{ep_row['videos/observation.images.camera/chunk_index']:03d}/file-"
                        f"{ep_row['videos/observation.images.camera/file_index']:03d}.mp4")
        start = ep_row["videos/observation.images.camera/from_timestamp"]
        decoded = decode_at(video, [start + t for t in ts])
        assert min(psnr_db(d, o) for d, o in zip(decoded, chunk)) > 30.0

    stats = json.loads((root / "meta" / "stats.json").read_text())
    assert stats["observation.state"]["count"] == [12]
    np.testing.assert_allclose(stats["observation.state"]["mean"],
                               np.array(frames["observation.state"]).mean(axis=0), atol=1e-5)
    assert np.array(stats["observation.images.camera"]["mean"]).shape == (3, 1, 1)


def test_discard_leaves_no_trace_and_a_crash_loses_only_the_open_episode(tmp_path, testdata):
    root = tmp_path / "ds"
    images = _images(testdata, 6)
    writer = LeRobotWriter(root)
    _record(writer, images[:3], "first")
    before = sorted(p.relative_to(root) for p in root.rglob("*"))
    info_before = (root / "meta" / "info.json").read_text()
    writer.begin("thrown away")
    for i, image in enumerate(images):
        writer.add(_sample(i, image))
    writer.discard()
    assert sorted(p.relative_to(root) for p in root.rglob("*")) == before
    assert (root / "meta" / "info.json").read_text() == info_before
    assert "thrown away" not in load_tasks(root).index

    # an episode cut short (the process dies): the staging folder and a half-moved data
    # file are left behind; the next session removes them and goes on at episode 1
    writer.begin("cut short")
    for i, image in enumerate(images):
        writer.add(_sample(i, image))
    orphan = root / "data" / "chunk-000" / "file-001.parquet"
    orphan.write_bytes(b"half written")
    del writer
    writer = LeRobotWriter(root)
    assert not orphan.exists() and not (root / ".staging").exists()
    assert writer.total_episodes == 1 and len(load_frames(root)) == 3
    assert _record(writer, images[3:], "second").episode_index == 1
    assert load_frames(root)["index"] == list(range(6))


def test_bad_input_is_refused_and_never_corrupts_the_dataset(tmp_path, testdata):
    root = tmp_path / "ds"
    images = _images(testdata, 3)
    writer = LeRobotWriter(root)
    with pytest.raises(InvalidInputError, match="task"):
        writer.begin("   ")
    with pytest.raises(InvalidInputError, match="no episode"):
        writer.add(_sample(0, images[0]))
    _record(writer, images, "ok")
    writer.begin("other size")
    with pytest.raises(ConfigError, match="observation.images.camera"):
        writer.add(_sample(0, np.zeros((100, 100, 3), np.uint8)))
    assert not writer.recording and info(root)["total_episodes"] == 1
    with pytest.raises(ConfigError, match="fps"):
        LeRobotWriter(root, fps=15)
    (tmp_path / "other").mkdir()
    (tmp_path / "other" / "notes.txt").write_text("mine")
    with pytest.raises(ConfigError, match="not empty"):
        LeRobotWriter(tmp_path / "other")


NUMERIC = ("observation.state", "action", "observation.hand.keypoints_px",
           "observation.gesture", "observation.target_R", "observation.latency_ms",
           "timestamp", "index")


def _array(column) -> np.ndarray:
    """A parquet list column as pandas gives it (object arrays of arrays) → (N, ...) float."""
    def nested(v):
        return [nested(x) for x in v] if isinstance(v, (list, np.ndarray)) and \
            np.asarray(v).dtype == object else np.asarray(v, np.float64)
    return np.array([nested(v) for v in column], np.float64)


def _quantile(values: np.ndarray, q: float) -> np.ndarray:
    """numpy's quantile over frames, NaN left out; an element NaN in every frame reads 0
    (the stats' rule, as for min, max, mean and std)."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        return np.nan_to_num(np.nanquantile(values, q, axis=0), nan=0.0)


def test_stats_carry_lerobots_quantiles_exact_per_episode_and_count_weighted_over_them(
        tmp_path, testdata):
    import pandas as pd

    root = tmp_path / "ds"
    images = _images(testdata, 14)
    _record(LeRobotWriter(root, fps=30), images[:9], "first")
    data0 = pd.read_parquet(root / "data/chunk-000/file-000.parquet")
    one = json.loads((root / "meta" / "stats.json").read_text())
    for key in NUMERIC:  # one episode: the quantiles of exactly the recorded data
        values = _array(data0[key])
        values = values if values.ndim > 1 else values[:, None]
        for name, q in (("q01", 0.01), ("q10", 0.10), ("q50", 0.50), ("q90", 0.90),
                        ("q99", 0.99)):
            np.testing.assert_allclose(one[key][name], _quantile(values, q),
                                       rtol=1e-6, atol=1e-6, err_msg=f"{key} {name}")
    assert "q01" not in one["observation.images.camera"]

    _record(LeRobotWriter(root, fps=30), images[9:], "second", t0=300.0)  # a new session
    data1 = pd.read_parquet(root / "data/chunk-000/file-001.parquet")
    episodes = load_episodes(root)
    both = json.loads((root / "meta" / "stats.json").read_text())
    for key in NUMERIC:
        per_episode, counts = [], []
        for ep, data in ((0, data0), (1, data1)):
            values = _array(data[key])
            values = values if values.ndim > 1 else values[:, None]
            q99 = _quantile(values, 0.99)
            np.testing.assert_allclose(_array([episodes[f"stats/{key}/q99"][ep]])[0], q99,
                                       rtol=1e-6, atol=1e-6, err_msg=f"episode {ep} {key}")
            per_episode.append(q99)
            counts.append(int(np.isfinite(values).sum(axis=0).max()))
        weighted = (counts[0] * per_episode[0] + counts[1] * per_episode[1]) / sum(counts)
        np.testing.assert_allclose(both[key]["q99"], weighted, rtol=1e-6, atol=1e-6,
                                   err_msg=f"stats.json {key}")
    assert both["observation.hand.keypoints_px"]["count"] == [8 + 4]  # frame 0 has no hand


def test_merging_with_stats_written_without_quantiles_claims_none():
    from app.record import stats as S

    old = {k: v for k, v in S.vector_stats(np.arange(6.0)[:, None]).items()
           if k not in S.QUANTILES}
    new = S.vector_stats(np.arange(4.0)[:, None])
    merged = S.merge(old, new)
    assert merged["count"].tolist() == [10] and not set(S.QUANTILES) & set(merged)
    assert S.merge(new, new)["q50"].tolist() == [1.5]
