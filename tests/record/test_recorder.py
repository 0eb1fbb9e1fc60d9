"""The recorder behind the pipeline: never blocks it, counts what it drops, splits episodes."""

from __future__ import annotations

import time

import cv2
import numpy as np
import pytest
from readers import decode_at, info, load_episodes, load_frames, load_tasks, psnr_db

from app.errors import ConfigError, InvalidInputError
from app.record import AutoSplit, LeRobotWriter, Recorder
from app.seam.snapshot import GestureReport, RobotView, StateSnapshot
from app.types import Frame, Gesture

JOINTS = tuple(f"right_j{i}" for i in range(7))


def _snap(i: int, image: np.ndarray, gesture: Gesture = Gesture.OPEN, t0: float = 0.0):
    frame = Frame(image_bgr=image, timestamp_s=t0 + i / 30, index=i, source="test")
    robot = RobotView(joint_names=JOINTS, q=np.full(7, 0.01 * i), tool_R=np.zeros(3))
    return StateSnapshot(seq=i, time_s=t0 + i / 30, frame=frame, source="test",
                         gesture=GestureReport(gesture=gesture), robot=robot,
                         latencies_ms={"perception": 1.0})


class SlowWriter(LeRobotWriter):
    """The real writer, made slower than the camera (a slow disk)."""

    def add(self, sample) -> None:
        time.sleep(0.02)  # time passing: a disk slower than the camera
        super().add(sample)


def _image(testdata):
    photo = cv2.imread(str(sorted((testdata / "hands").glob("*.jpg"))[0]))
    return np.ascontiguousarray(cv2.resize(photo, (320, 240)))


def test_a_slow_writer_drops_and_counts_frames_but_never_blocks_the_caller(tmp_path, testdata):
    image = _image(testdata)
    recorder = Recorder(SlowWriter(tmp_path / "ds"), max_frames=8)
    recorder.start("slow disk")
    calls = []
    for i in range(120):
        t = time.perf_counter()
        recorder.on_snapshot(_snap(i, image))
        recorder.on_snapshot(_snap(i, image))  # the same frame again is not recorded twice
        calls.append(time.perf_counter() - t)
    status = recorder.status
    assert status.dropped > 0 and status.frames + status.dropped == 120
    assert np.median(calls) < 1e-3  # the pipeline's side: a queue put, no waiting
    recorder.stop()
    assert recorder.drain(60)
    assert recorder.dataset.total_frames == status.frames
    recorder.close()


def test_auto_split_on_fist_and_on_length(tmp_path, testdata):
    image = _image(testdata)
    recorder = Recorder(LeRobotWriter(tmp_path / "ds"), auto=AutoSplit(on_fist=True))
    recorder.start("until the fist")
    for i in range(10):
        recorder.on_snapshot(_snap(i, image, Gesture.FIST if i >= 6 else Gesture.OPEN))
    assert not recorder.status.recording and recorder.status.saved == 1
    assert recorder.drain(30) and recorder.dataset.total_frames == 6
    recorder.close()

    recorder = Recorder(LeRobotWriter(tmp_path / "ds2"), auto=AutoSplit(max_length_s=0.5))
    recorder.start("half-second takes")
    for i in range(40):  # 40 frames at 30 fps of capture time: 1.3 s
        recorder.on_snapshot(_snap(i, image))
    recorder.stop()
    assert recorder.drain(30)
    lengths = [15, 15, 10]  # frames 0-14 span 0.47 s; frame 15 (0.5 s) opens the next
    assert recorder.dataset.total_episodes == 3
    assert list(load_episodes(tmp_path / "ds2")["length"]) == lengths
    recorder.close()


def test_commands_are_refused_in_the_wrong_state_or_without_a_dataset(tmp_path):
    recorder = Recorder(LeRobotWriter(tmp_path / "ds"))
    with pytest.raises(InvalidInputError, match="no episode"):
        recorder.stop()
    recorder.start("a")
    with pytest.raises(InvalidInputError, match="already"):
        recorder.start("b")
    recorder.discard()
    with pytest.raises(InvalidInputError, match="task"):
        recorder.start(" ")
    recorder.close()
    with pytest.raises(ConfigError, match="--dataset"):
        Recorder(None).start("x")


def test_an_episode_open_at_shutdown_is_saved_and_reads_back(tmp_path, testdata):
    """A clean stop (Ctrl-C, SIGTERM, app.stop) closes the recorder mid-episode: the episode
    is saved with every frame offered, as a Stop & save would, and the readers find it."""
    image = _image(testdata)
    root = tmp_path / "ds"
    recorder = Recorder(LeRobotWriter(root, fps=30))
    recorder.start("saved at shutdown")
    for i in range(12):
        recorder.on_snapshot(_snap(i, image))
    assert recorder.status.recording and recorder.status.frames == 12
    recorder.close()  # no stop(): the app is shutting down
    assert info(root)["total_episodes"] == 1 and info(root)["total_frames"] == 12
    frames = load_frames(root)
    assert list(frames["frame_index"]) == list(range(12))
    np.testing.assert_allclose(np.asarray(frames["observation.state"])[:, 0],
                               [0.01 * i for i in range(12)], atol=1e-6)
    assert list(load_episodes(root)["length"]) == [12]
    assert list(load_tasks(root).index) == ["saved at shutdown"]
    video = root / "videos/observation.images.camera/chunk-000/file-000.mp4"
    decoded = decode_at(video, list(frames["timestamp"]))
    assert len(decoded) == 12 and min(psnr_db(d, image) for d in decoded) > 30.0
    assert not (root / ".staging").exists()
    from app.record.inspect import check

    assert check(root) == []
