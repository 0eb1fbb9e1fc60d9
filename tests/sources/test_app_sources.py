"""Frame sources with real OpenCV: specs, latest-frame-wins, drops, reopen, the demo."""

from __future__ import annotations

import json
import time
from pathlib import Path

import cv2
import numpy as np
import pytest
from apphelpers import FakeClock, wait_until

from app.config import DEFAULT_PROFILE, SourceConfig
from app.errors import ConfigError, SourceError
from app.geometry.mapper import HandMapper
from app.geometry.profile import CalibrationProfile
from app.gestures.classifier import GestureClassifier
from app.sim import DemoSource
from app.sim.demo_profile import demo_profile
from app.sources import (
    VALID_FORMS,
    LatestFrameSlot,
    OpenCVSource,
    PushSource,
    ScriptedFrame,
    open_source,
    parse_source_spec,
)
from app.types import Frame, Gesture


def _jpeg(image: np.ndarray) -> bytes:
    ok, buf = cv2.imencode(".jpg", image)
    assert ok
    return buf.tobytes()


def test_source_specs_parse_and_bad_ones_list_the_valid_forms() -> None:
    assert parse_source_spec("camera:2").target == 2
    assert parse_source_spec("url:rtsp://cam/stream").target == "rtsp://cam/stream"
    assert parse_source_spec("folder:/tmp/x").kind == "folder"
    assert parse_source_spec("demo").kind == "demo"
    for bad in ("webcam", "camera:x", "url:cam", "file:", "screen:1"):
        with pytest.raises(ConfigError) as err:
            parse_source_spec(bad)
        for form in VALID_FORMS:
            assert form in str(err.value)
    with pytest.raises(SourceError, match="does not exist"):
        open_source("file:/nonexistent/video.avi", SourceConfig())


def test_slot_hands_out_only_the_newest_frame() -> None:
    slot = LatestFrameSlot()
    image = np.zeros((4, 4, 3), np.uint8)
    for i in range(3):
        slot.put(Frame(image, time.monotonic(), i))
    assert slot.wait_newer(-1, 0.1).index == 2
    assert slot.wait_newer(2, 0.05) is None


def test_corrupt_and_wrong_size_frames_are_dropped_and_counted() -> None:
    source = PushSource(SourceConfig(max_width=800, max_height=600))
    source.start()
    good = np.full((480, 640, 3), 90, np.uint8)
    assert source.push_jpeg(_jpeg(good))
    assert not source.push_jpeg(b"\xff\xd8 this is not a jpeg")
    assert not source.push_jpeg(b"")
    assert not source.push_jpeg(_jpeg(np.zeros((16, 16, 3), np.uint8)))
    assert not source.push_jpeg(_jpeg(np.zeros((700, 1000, 3), np.uint8)))
    stats = source.stats
    assert (stats.frames, stats.dropped) == (1, 4)
    assert "more than the 800x600" in stats.last_error
    frame = source.wait_newer(-1, 0.1)
    assert frame.image_bgr.shape == (480, 640, 3)


def _write_video(path: Path, n: int) -> None:
    writer = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"MJPG"), 30.0, (160, 120))
    for i in range(n):
        writer.write(np.full((120, 160, 3), 10 * i % 255, np.uint8))
    writer.release()


@pytest.mark.slow
def test_a_camera_that_disappears_is_reopened_with_backoff(tmp_path: Path) -> None:
    # A video file opened as a "camera": when it stops delivering, the source reopens it;
    # once the device is gone for good, it keeps retrying (status "reopening") with back-off.
    video = tmp_path / "cam.avi"
    _write_video(video, 5)
    source = OpenCVSource(str(video), "camera", SourceConfig(reopen_min_s=0.05,
                                                             reopen_max_s=0.2))
    source.open_once()
    source.start()
    try:
        wait_until(lambda: source.stats.reopen_attempts >= 2, 5.0, "two reopens", poll_s=0.02)
        assert source.stats.frames >= 10  # frames came again after a reopen
        video.unlink()
        stats = wait_until(lambda: (s := source.stats).status == "reopening"
                           and "unavailable" in s.last_error and s, 5.0, "reopening, unavailable")
        attempts = stats.reopen_attempts
        time.sleep(0.5)  # time passing: the tries over 0.5 s
        # capped back-off: a few more tries in 0.5 s, not hundreds
        assert 1 <= source.stats.reopen_attempts - attempts <= 6
    finally:
        source.stop()


@pytest.mark.slow
def test_demo_operator_plays_open_index_move_and_matches_the_default_profile() -> None:
    source = DemoSource(SourceConfig())
    classifier = GestureClassifier()
    seen = []
    for t in np.arange(0.0, 7.0, 0.1):
        pose, anchor = source.phase_at(t)
        image, hand = source.render(t)
        assert image.shape == (480, 640, 3)
        seen.append(classifier.classify(hand))
        if pose == "index":
            # the fingertip pixel maps back onto the scripted table point (3 cm hand height
            # gives a few mm of parallax)
            profile = CalibrationProfile.load(DEFAULT_PROFILE)
            xy = profile.plane.pixel_to_plane(hand.keypoints_px[8].reshape(1, 2))[0]
            assert np.linalg.norm(xy - anchor) < 0.01
    assert Gesture.OPEN in seen and Gesture.INDEX in seen
    # open → index → … in that order, repeatedly
    changes = [g for i, g in enumerate(seen) if i == 0 or g != seen[i - 1]]
    assert changes[:4] == [Gesture.OPEN, Gesture.INDEX, Gesture.OPEN, Gesture.INDEX]
    source.start()
    try:
        frame = source.wait_newer(-1, 2.0)
        assert isinstance(frame, ScriptedFrame) and len(frame.hands) == 1
    finally:
        source.stop()


def test_default_profile_is_the_demo_rig() -> None:
    saved = CalibrationProfile.load(DEFAULT_PROFILE)
    built = demo_profile()
    uv = np.array([[320.0, 240.0], [100.0, 400.0]])
    np.testing.assert_allclose(HandMapper(saved).pixel_to_robot(uv),
                               HandMapper(built).pixel_to_robot(uv), atol=1e-9)


@pytest.mark.slow
def test_demo_board_on_the_table_is_detected_where_the_rig_puts_it() -> None:
    from app.geometry.board import Board
    from app.sim.board_render import board_overlay
    from app.ui.wizard.demo_board import table_board_pose

    source = DemoSource(SourceConfig())
    board = Board.parse("chessboard:9x6:25mm")
    source.add_overlay(board_overlay(board, table_board_pose(source, (0.0, 0.35))))
    image, _ = source.render(0.0, draw_hand=False)
    found = board.detect(image)
    assert found is not None
    # the board's first inner corner lies on the table point (0, 0.35) m
    expected = source.rig.project(np.array([[0.0, 0.35, 0.0]]))[0]
    first = found.image_px[np.argmin(np.linalg.norm(found.object_m, axis=1))]
    assert np.linalg.norm(first - expected) < 1.0


def test_folder_source_plays_images_and_counts_unreadable_ones(tmp_path: Path) -> None:
    from app.sources import FolderSource

    for i in range(2):
        cv2.imwrite(str(tmp_path / f"{i}.png"), np.full((60, 80, 3), 40 * (i + 1), np.uint8))
    (tmp_path / "2.jpg").write_bytes(b"not an image")
    source = FolderSource(tmp_path, SourceConfig(fps=50.0, loop=False))
    source.start()
    try:
        _ = source.wait_newer(-1, 2.0)
        wait_until(lambda: source.stats.status == "ended", 3.0, "the folder's end", poll_s=0.02)
        stats = source.stats
        assert (stats.frames, stats.dropped, stats.status) == (2, 1, "ended")
        assert "2.jpg" in stats.last_error
    finally:
        source.stop()
    empty = tmp_path / "empty"
    empty.mkdir()
    with pytest.raises(SourceError, match="no .jpg"):
        FolderSource(empty, SourceConfig())


def test_record_then_replay_with_the_recorded_timing(tmp_path: Path) -> None:
    from app.sources import FrameRecorder, ReplaySource

    recorder = FrameRecorder(tmp_path / "rec")
    t0 = 100.0
    for i in range(5):
        image = np.full((48, 64, 3), 30 * i, np.uint8)
        recorder.add(Frame(image, t0 + 0.1 * i, i, "camera:0"), {"seq": i})
    recorder.close()
    assert recorder.written == 5
    with pytest.raises(SourceError, match="already holds a recording"):
        FrameRecorder(tmp_path / "rec")
    source = open_source(f"replay:{tmp_path / 'rec'}", SourceConfig(loop=False))
    assert isinstance(source, ReplaySource)
    source.start()
    try:
        times, last, values = [], -1, []
        while len(times) < 5:
            frame = source.wait_newer(last, 2.0)
            assert frame is not None
            last = frame.index
            times.append(frame.timestamp_s)
            values.append(int(frame.image_bgr[0, 0, 0]))
        assert np.allclose(np.diff(times), 0.1, atol=0.05)  # the recorded 100 ms gaps
        assert np.allclose(values, [0, 30, 60, 90, 120], atol=3)  # JPEG round trip
    finally:
        source.stop()


def test_replay_keeps_each_recorded_gap_on_its_clock_and_loops(tmp_path: Path) -> None:
    """On a fake clock the replay's pacing is exact: every frame is published at its
    recorded offset, and a looping replay starts the next pass right after the last."""
    from app.sources import FrameRecorder, ReplaySource

    recorder = FrameRecorder(tmp_path / "rec")
    for i, t_s in enumerate((50.0, 50.1, 50.35, 50.4)):
        recorder.add(Frame(np.full((48, 64, 3), 40 * i, np.uint8), t_s, i, "camera:0"), {})
    recorder.close()
    published: list[Frame] = []

    class Seen(ReplaySource):
        def _publish(self, frame: Frame) -> None:
            published.append(frame)
            super()._publish(frame)

    source = Seen(tmp_path / "rec", SourceConfig(loop=True), clock=FakeClock(t0_s=7.0))
    source.start()
    try:
        wait_until(lambda: len(published) >= 8, 5.0, "two passes of the replay")
    finally:
        source.stop()
    times = [f.timestamp_s for f in published[:8]]
    assert times[0] == pytest.approx(7.0)
    assert np.diff(times) == pytest.approx([0.1, 0.25, 0.05, 0.0, 0.1, 0.25, 0.05], abs=1e-9)
    assert [int(f.image_bgr[0, 0, 0]) for f in published[:5]] == \
        pytest.approx([0, 40, 80, 120, 0], abs=3)


def test_frame_recorder_counts_a_failed_write_and_goes_on(tmp_path: Path) -> None:
    from app.sources import FrameRecorder

    recorder = FrameRecorder(tmp_path / "rec")
    recorder.add(Frame(np.zeros((48, 64, 3), np.uint8), 1.0, 0, "camera:0"), {"seq": 0})
    recorder.add(Frame(np.zeros((0, 0, 3), np.uint8), 1.1, 1, "camera:0"), {"seq": 1})
    recorder.add(Frame(np.zeros((48, 64, 3), np.uint8), 1.2, 2, "camera:0"), {"seq": 2})
    recorder.close()
    assert (recorder.written, recorder.failed) == (2, 1)
    assert recorder.last_error
    lines = (tmp_path / "rec" / "frames.jsonl").read_text().splitlines()
    assert [json.loads(line)["index"] for line in lines] == [0, 2]


def _rotated_video(tmp_path: Path) -> Path:
    """A 64x48 H.264 file with a white block top-left, its container saying to turn it a
    quarter for display (Debian's ffmpeg: ``rotate`` metadata before FFmpeg 6,
    ``-display_rotation`` from 6 on)."""
    import shutil
    import subprocess

    import av
    from conftest import missing

    if shutil.which("ffmpeg") is None:
        missing("ffmpeg (Debian's 'ffmpeg') is needed to tag a video's rotation")
    raw = tmp_path / "raw.mp4"
    with av.open(str(raw), "w") as container:
        stream = container.add_stream("libx264", rate=10)
        stream.width, stream.height, stream.pix_fmt = 64, 48, "yuv420p"
        image = np.zeros((48, 64, 3), np.uint8)
        image[:12, :20] = 255
        for _ in range(3):
            for packet in stream.encode(av.VideoFrame.from_ndarray(image, format="bgr24")):
                container.mux(packet)
        for packet in stream.encode():
            container.mux(packet)
    tagged = tmp_path / "tagged.mp4"
    for args in (["-i", str(raw), "-c", "copy", "-metadata:s:v:0", "rotate=90"],
                 ["-display_rotation:v:0", "90", "-i", str(raw), "-c", "copy"]):
        subprocess.run(["ffmpeg", "-v", "error", "-y", *args, str(tagged)], check=False)
        cap = cv2.VideoCapture(str(tagged))
        if cap.get(cv2.CAP_PROP_ORIENTATION_META) % 360:
            return tagged
    raise AssertionError("ffmpeg wrote no rotation that OpenCV reads")


@pytest.mark.slow
def test_a_video_tagged_with_a_rotation_is_shown_as_players_show_it(tmp_path: Path) -> None:
    """Whatever this OpenCV's default (it auto-rotates in some builds, not in others), a
    file source's frames are turned as ffmpeg's own decoder turns them for display."""
    import subprocess

    video = _rotated_video(tmp_path)
    shown = tmp_path / "shown.png"
    subprocess.run(["ffmpeg", "-v", "error", "-y", "-i", str(video), "-frames:v", "1",
                    str(shown)], check=True)
    expected = cv2.imread(str(shown))
    source = OpenCVSource(str(video), "file", SourceConfig(every_frame=True))
    source.open_once()
    source.start()
    try:
        frame = source.wait_newer(-1, timeout_s=10.0)
    finally:
        source.stop()
    assert frame is not None
    assert frame.image_bgr.shape == expected.shape == (64, 48, 3)
    diff = np.abs(frame.image_bgr.astype(int) - expected.astype(int))
    assert diff.mean() < 2.0, f"mean |diff| {diff.mean():.1f} against ffmpeg's upright frame"
