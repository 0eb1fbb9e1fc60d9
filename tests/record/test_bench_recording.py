"""``handsfree bench e2e`` prints the recording row (timings not judged, counts are)."""

from __future__ import annotations

import pytest

from app.cli import main


@pytest.mark.slow
def test_bench_recording_row(capsys):
    assert main(["bench", "e2e", "--duration", "7", "--warmup", "1", "--viewers", "0",
                 "--photos", "", "--no-demo"]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert not any(line.startswith("| input |") for line in lines), "--no-demo: no input rows"
    at = next(i for i, line in enumerate(lines) if line.startswith("| recording |"))
    cells = [c.strip() for c in lines[at + 2].strip("|").split("|")]
    off, on = ([float(v) for v in cells[k].split(" / ")] for k in (1, 2))
    assert 0 < off[0] <= off[1] and 0 < on[0] <= on[1]
    recorded, dropped = (int(v) for v in cells[4].split(" / "))
    assert recorded > 10 and dropped >= 0
    print("\n".join(lines[at:at + 3]), flush=True)
