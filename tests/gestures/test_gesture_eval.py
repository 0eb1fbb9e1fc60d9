"""The labelled-data evaluation end to end: labels.csv, photos and a video, the real
tracker, today's classifier and the paper's rules."""

from __future__ import annotations

import shutil
from pathlib import Path

import cv2
import pytest

from app.bench.gesture_eval import default_classifiers, main, read_labels, run_clips
from app.errors import InvalidInputError
from app.types import Gesture


def _labelled_folder(testdata: Path, folder: Path) -> None:
    """The 20 HaGRID photos ("call", "four": poses that are none of the four gestures) as
    photos, and the "four" ones as a video, each photo shown for 3 frames."""
    rows = ["file,first_frame,last_frame,label,split"]
    photos = sorted((testdata / "hands").glob("*.jpg"))
    for p in photos:
        shutil.copy(p, folder / p.name)
        rows.append(f"{p.name},,,other:{p.name.split('_')[0]},held-out")
    fours = [cv2.resize(cv2.imread(str(p)), (480, 640)) for p in photos if "four" in p.name]
    video = cv2.VideoWriter(str(folder / "fours.avi"), cv2.VideoWriter_fourcc(*"MJPG"), 30,
                            (480, 640))
    for image in fours:
        for _ in range(3):
            video.write(image)
    video.release()
    rows.append(f"fours.avi,0,{3 * len(fours) - 1},other:four,held-out")
    (folder / "labels.csv").write_text("\n".join(rows) + "\n")


@pytest.mark.slow
def test_no_false_command_on_real_poses_that_are_none_of_the_gestures(
        testdata, hand_tracker, tmp_path, capsys) -> None:
    _labelled_folder(testdata, tmp_path)
    clips = read_labels(tmp_path)
    assert len(clips) == 21 and sum(len(c.labels) for c in clips) == 50
    results = run_clips(clips, hand_tracker(max_hands=2), default_classifiers())
    robust, paper = results["robust"], results["paper"]
    print("\n" + robust.table() + "\n" + paper.table())
    for g in (Gesture.OPEN, Gesture.INDEX, Gesture.PINCH):
        assert robust.per_gesture[g].false_positives == 0, robust.confusion
    assert robust.per_gesture[Gesture.INDEX].negatives == 50
    # the paper's rules call some of these poses OPEN or INDEX
    assert paper.per_gesture[Gesture.OPEN].false_positives + \
        paper.per_gesture[Gesture.INDEX].false_positives > 0, paper.confusion
    # none of the four gestures is in this set: their recall is not measured, and says so
    assert len(robust.failures()) == 4
    assert main([str(tmp_path), "--split", "held-out"]) == 0
    assert "## robust" in capsys.readouterr().out


def test_labels_csv_errors_name_the_row_and_what_to_write(tmp_path) -> None:
    with pytest.raises(InvalidInputError, match="no labels.csv"):
        read_labels(tmp_path)
    (tmp_path / "a.jpg").write_bytes(b"")
    (tmp_path / "labels.csv").write_text("file,first_frame,last_frame,label,split\n"
                                         "a.jpg,,,wave,held-out\n")
    with pytest.raises(InvalidInputError, match=r"labels.csv:2: label 'wave'"):
        read_labels(tmp_path)
    (tmp_path / "labels.csv").write_text("file,first_frame,last_frame,label,split\n"
                                         "a.jpg,5,2,open,held-out\n")
    with pytest.raises(InvalidInputError, match="first ≤ last"):
        read_labels(tmp_path)
    (tmp_path / "labels.csv").write_text("file,first_frame,last_frame,label,split\n"
                                         "b.jpg,,,open,test\n")
    with pytest.raises(InvalidInputError, match="no file 'b.jpg'"):
        read_labels(tmp_path)
