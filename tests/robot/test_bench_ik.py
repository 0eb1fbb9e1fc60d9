"""``handsfree bench ik`` runs and reports what it timed."""

from __future__ import annotations

import re

from app.cli import main


def test_bench_ik_prints_the_table(capsys):
    assert main(["bench", "ik", "-n", "20"]) == 0
    out = capsys.readouterr().out
    assert "20 random targets on W" in out
    for row in ("QP step", "cold solve from home", "tracking solve", "control tick",
                "reference: PlaCo FK update"):
        line = next(ln for ln in out.splitlines() if ln.startswith(f"| {row}"))
        cells = [c.strip() for c in line.strip("|").split("|")]
        assert float(cells[2]) > 0 and float(cells[3]) >= float(cells[2])
    solved = float(re.search(r"within 1 mm: ([\d.]+) %", out).group(1))
    assert solved >= 95.0
