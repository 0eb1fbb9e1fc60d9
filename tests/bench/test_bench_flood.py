"""``handsfree bench flood`` runs, stops by itself and prints its rows (a short run: the
figures themselves are the README's, measured with the defaults; the RSS after an attack,
which ``--settle`` waits for, is printed, not judged here)."""

from __future__ import annotations

import pytest

pytestmark = pytest.mark.slow


def test_the_flood_bench_prints_a_row_per_attack_and_stops(capsys) -> None:
    from app.bench.flood import cli

    assert cli(["--seconds", "1", "--limits", "app", "--idle", "5", "--half-open", "5",
                "--viewers", "1", "--mb", "1", "--settle", "0.5"]) == 0
    out = capsys.readouterr().out
    rows = [line for line in out.splitlines() if line.startswith("| app |")]
    assert len(rows) == 4, out
    assert "no attack" in rows[0] and "flood:" in rows[1] and "half-open" in rows[2]
    assert "1 viewers sending" in rows[3]
    for line in rows:   # the API port's e-stop and the e-stop port's, all answered
        cells = line.split("|")
        assert cells[6].strip() == "0" and cells[10].strip() == "0", line
    assert "load average before" in out and "load average after" in out
