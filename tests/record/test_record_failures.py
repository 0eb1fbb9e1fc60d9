"""A failed save never kills the recorder, and the recorder never touches a user's file.

The failures are the ones seen against the running app: a task the files cannot hold (a
lone surrogate, which used to pass the API and fail at save with UnicodeEncodeError) and
a full disk (the real writer, whose parquet write is made to fail with ENOSPC as a full
disk fails it). In both, the episode is dropped, the earlier episodes read back, the
status says what happened, and the next episode records.
"""

from __future__ import annotations

import errno

import numpy as np
import pytest
from readers import info, load_frames
from test_recorder import _image, _snap

from app.errors import ConfigError, InvalidInputError, RecordingError
from app.record import LeRobotWriter, Recorder, dataset_folder
from app.record import lerobot_writer as writer_module
from app.record.commands import apply_record, record_from_json


def _episode(recorder: Recorder, image: np.ndarray, task: str, n: int = 6, t0: float = 0.0):
    recorder.start(task)
    for i in range(n):
        recorder.on_snapshot(_snap(i, image, t0=t0))
    recorder.stop()
    assert recorder.drain(60)


class _UnsavableTask(LeRobotWriter):
    """The real writer, given a task the page and the API now refuse (a lone surrogate)
    as if it had slipped through."""

    def begin(self, task: str) -> int:
        return super().begin(task + "\ud83e")


def test_a_failed_save_drops_the_episode_and_the_next_one_records(tmp_path, testdata):
    image = _image(testdata)
    root = tmp_path / "ds"
    recorder = Recorder(LeRobotWriter(root))
    _episode(recorder, image, "first, kept")
    recorder.dataset.__class__ = _UnsavableTask
    _episode(recorder, image, "unsavable", t0=10.0)
    status = recorder.status
    assert status.saved == 1 and status.failed == 1, status
    assert "not saved" in status.last_error and "UnicodeEncodeError" in status.last_error
    assert status.episode_index == 1 and not status.recording
    assert info(root)["total_episodes"] == 1 and len(load_frames(root)) == 6
    assert not (root / ".staging").exists()
    from app.ui.page.record_panel import record_view

    shown = record_view(recorder).text  # what every viewer's Record folder says
    assert "1 lost to a failed save" in shown and "UnicodeEncodeError" in shown

    recorder.dataset.__class__ = LeRobotWriter
    _episode(recorder, image, "after the failure", t0=20.0)
    assert recorder.status.saved == 2 and recorder.status.last_error == ""
    assert info(root)["total_episodes"] == 2 and len(load_frames(root)) == 12
    recorder.close()


def test_a_full_disk_mid_episode_ends_it_and_recording_is_refused_while_full(
        tmp_path, testdata, monkeypatch):
    image = _image(testdata)
    root = tmp_path / "ds"
    recorder = Recorder(LeRobotWriter(root))
    _episode(recorder, image, "before the disk filled")

    real_write = writer_module.pq.write_table

    def disk_full(*args, **kwargs):
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(writer_module.pq, "write_table", disk_full)
    _episode(recorder, image, "while full", t0=10.0)
    status = recorder.status
    assert status.saved == 1 and status.failed == 1 and "No space left" in status.last_error
    assert info(root)["total_episodes"] == 1

    free = dataset_folder.shutil.disk_usage(root)
    monkeypatch.setattr(dataset_folder.shutil, "disk_usage",
                        lambda path: free._replace(free=10 * 2**20))
    with pytest.raises(RecordingError, match="MB free"):
        recorder.start("still full")
    assert not recorder.status.recording

    monkeypatch.setattr(dataset_folder.shutil, "disk_usage", lambda path: free)
    monkeypatch.setattr(writer_module.pq, "write_table", real_write)
    _episode(recorder, image, "space again", t0=20.0)
    assert recorder.status.saved == 2 and info(root)["total_episodes"] == 2
    assert len(load_frames(root)) == 12
    recorder.close()


def test_a_discard_whose_video_will_not_close_still_drops_the_episode(tmp_path, testdata):
    image = _image(testdata)
    writer = LeRobotWriter(tmp_path / "ds")
    writer.begin("video breaks")
    writer.add(_snap_sample(image))
    video = writer._episode.video
    video.close()  # closing twice raises in PyAV: the old failure path
    writer.discard()
    assert not writer.recording and not (tmp_path / "ds" / ".staging").exists()


def _snap_sample(image):
    from app.record.sample import sample_of

    return sample_of(_snap(0, image), None, False)


@pytest.mark.parametrize("task, why", [
    ("pick \ud83e", "not valid Unicode"),
    ("pick\x00the cube", "control character"),
    ("pick\nthe cube", "control character"),
    ("pick \u202ethe cube", "control character"),
    ("x" * 501, "at most 500"),
    (" ", "needs a task"),
    (7, "needs .task."),
])
def test_a_task_is_refused_with_the_reason(tmp_path, task, why):
    recorder = Recorder(LeRobotWriter(tmp_path / "ds"))
    with pytest.raises(InvalidInputError, match=why):
        apply_record(recorder, record_from_json({"action": "start", "task": task}))
    assert not recorder.status.recording
    recorder.close()


def test_dataset_on_a_file_is_refused_with_the_reason(tmp_path):
    path = tmp_path / "notes.txt"
    path.write_text("mine")
    with pytest.raises(ConfigError, match="is a file, not a folder"):
        LeRobotWriter(path)
    assert path.read_text() == "mine"


def test_a_folder_that_is_neither_empty_nor_a_dataset_is_refused_and_left_alone(tmp_path):
    mine = tmp_path / "mine"
    mine.mkdir()
    (mine / "holiday.jpg").write_bytes(b"\xff\xd8 not ours")
    with pytest.raises(ConfigError, match="not empty"):
        LeRobotWriter(mine)
    staged = tmp_path / "staged"
    (staged / ".staging").mkdir(parents=True)
    (staged / ".staging" / "thesis.tex").write_text("a user's file")
    with pytest.raises(ConfigError, match="did not write.*thesis.tex"):
        LeRobotWriter(staged)
    assert (staged / ".staging" / "thesis.tex").read_text() == "a user's file"
    assert (mine / "holiday.jpg").is_file()


def test_recovery_removes_only_what_the_recorder_wrote(tmp_path, testdata):
    image = _image(testdata)
    root = tmp_path / "ds"
    recorder = Recorder(LeRobotWriter(root))
    _episode(recorder, image, "kept")
    recorder.close()
    data = root / "data" / "chunk-000"
    (data / "file-001.parquet").write_bytes(b"a save cut short")  # ours, uncommitted
    (data / "file-notes.parquet").write_bytes(b"a user's file")   # not a name we write
    (root / ".staging").mkdir()
    (root / ".staging" / "video.mp4").write_bytes(b"an episode cut short")
    LeRobotWriter(root)
    assert not (data / "file-001.parquet").exists() and not (root / ".staging").exists()
    assert (data / "file-notes.parquet").read_bytes() == b"a user's file"
