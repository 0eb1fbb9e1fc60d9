"""``--every-frame``: recordings handed to the pipeline frame by frame, as fast as it takes
them, none skipped (real OpenCV files, folders and replays; a deliberately slow reader)."""

from __future__ import annotations

import time
from pathlib import Path

import cv2
import numpy as np
import pytest

from app.config import SourceConfig
from app.errors import ConfigError
from app.sources import FrameRecorder, open_source
from app.types import Frame
from app.ui.serve import build_parser, config_from_args

N_FRAMES = 6


def _gray(i: int) -> np.ndarray:
    return np.full((48, 64, 3), 30 * i + 20, np.uint8)


def _folder(root: Path) -> str:
    root.mkdir()
    for i in range(N_FRAMES):
        cv2.imwrite(str(root / f"{i:02d}.png"), _gray(i))
    return f"folder:{root}"


def _replay(root: Path) -> str:
    recorder = FrameRecorder(root)
    for i in range(N_FRAMES):  # recorded 1 s apart
        recorder.add(Frame(_gray(i), 100.0 + i, i, "camera:0"), {"seq": i})
    recorder.close()
    return f"replay:{root}"


def _video(root: Path) -> str:
    root.mkdir()
    path = root / "clip.avi"
    writer = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"MJPG"), 1.0, (64, 48))
    assert writer.isOpened()
    for i in range(N_FRAMES):  # 1 frame/s
        writer.write(_gray(i))
    writer.release()
    return f"file:{path}"


@pytest.mark.parametrize("make", [_folder, _replay, _video], ids=["folder", "replay", "file"])
def test_every_frame_reaches_a_slow_reader_in_order_without_waiting_for_the_recorded_rate(
        tmp_path, make) -> None:
    source = open_source(make(tmp_path / "rec"), SourceConfig(fps=1.0, loop=False,
                                                              every_frame=True))
    source.start()
    try:
        time.sleep(0.2)  # time passing: nothing comes unasked meanwhile
        assert source.stats.frames == 0, "nothing is handed over before a reader asks"
        values, last, t0 = [], -1, time.monotonic()
        while len(values) < N_FRAMES:
            frame = source.wait_newer(last, 2.0)
            assert frame is not None, f"frame {len(values)} never came"
            assert frame.index == last + 1, "a frame was skipped"
            last = frame.index
            values.append(int(frame.image_bgr[0, 0, 0]))
            time.sleep(0.03)  # time passing: a reader slower than the source reads files
        elapsed_s = time.monotonic() - t0
        stats = source.stats
    finally:
        source.stop()
    assert values == pytest.approx([30 * i + 20 for i in range(N_FRAMES)], abs=4)
    assert stats.replaced == 0 and stats.frames == N_FRAMES
    assert elapsed_s < 0.5 * N_FRAMES, "paced at the recorded 1 frame/s, not by the reader"


def test_every_frame_is_refused_for_a_live_source_and_set_for_a_recording(tmp_path) -> None:
    for live in ("demo", "camera:0", "browser", "auto"):
        with pytest.raises(ConfigError, match="--every-frame needs a file:, folder: or replay:"):
            config_from_args(build_parser().parse_args(["--source", live, "--every-frame"]))
    args = build_parser().parse_args(["--source", f"replay:{tmp_path}.mcap", "--every-frame"])
    assert config_from_args(args).source.every_frame
    assert not config_from_args(build_parser().parse_args([])).source.every_frame
