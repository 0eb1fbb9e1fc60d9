"""``handsfree bench e2e`` runs all three inputs and fills its table (timings not judged)."""

from __future__ import annotations

import pytest

from app.cli import main


@pytest.mark.slow
def test_bench_times_the_real_tracker_through_to_robot_commands(testdata, model_paths,
                                                                capsys):
    assert main(["bench", "e2e", "--duration", "4", "--warmup", "2", "--viewers", "2",
                 "--photos", str(testdata / "hands"), "--no-recording"]) == 0
    out = capsys.readouterr().out
    lines = [line for line in out.splitlines() if line.startswith("| ")]
    rows = {cells[0]: cells for cells in
            ([c.strip() for c in line.strip("|").split("|")] for line in lines[1:])}
    assert set(rows) == {"demo operator (scripted hands)", "hand photos → HandTracker",
                         "hand photos → HandTracker, told to point"}
    assert rows["hand photos → HandTracker"][3] == "n/a (no targets)"
    for label in ("demo operator (scripted hands)", "hand photos → HandTracker, told to point"):
        median, p95 = (float(v) for v in rows[label][3].split(" / "))
        assert 0 < median <= p95, rows[label]
    for cells in rows.values():
        assert float(cells[4]) > 0, "the page received no updates"
    # the figures come with the load they were measured at
    assert "load average before: " in out and "load average after: " in out
    assert "Run: quiet" in out or "Run: NOT QUIET" in out


def test_bench_says_so_when_the_photo_folder_is_empty(tmp_path, capsys):
    assert main(["bench", "e2e", "--duration", "1", "--warmup", "0", "--photos",
                 str(tmp_path)]) == 2
    assert "no .jpg photos" in capsys.readouterr().out
