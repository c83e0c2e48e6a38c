"""The run command's committed result (docs/results/quick: one table2_quick sweep from a fresh
clone): the table app re-makes the committed tables from the archived raw files exactly, so the
figures the README quotes come from the evidence beside them."""

from __future__ import annotations

from pathlib import Path

from dabi_exp.table import main as table_main

QUICK = Path(__file__).resolve().parents[1] / "docs" / "results" / "quick"


def test_the_committed_quick_tables_are_remade_exactly(tmp_path, capsys):
    assert table_main([str(QUICK), "--out", str(tmp_path)]) == 0
    capsys.readouterr()
    for name in ("summary.csv", "comparisons.csv", "table2.csv", "floor_tests.csv"):
        assert (tmp_path / name).read_text() == (QUICK / name).read_text(), name
    totals = {line.split(",")[0]: float(line.split(",")[3])
              for line in (QUICK / "summary.csv").read_text().splitlines()[1:]}
    # the README's figures: 16, 15 and 4 of 48 trials
    assert {k: round(v, 1) for k, v in totals.items()} == {"downsample": 33.3, "dabi": 31.2, "replay": 8.3}
    # and its test, fixed in the config before the run: the best method beats replay on these
    # trials at a Holm-adjusted one-sided Fisher p under 0.05
    rows = [line.split(",") for line in (QUICK / "floor_tests.csv").read_text().splitlines()[1:]]
    best = max(rows, key=lambda r: int(r[3]))
    assert best[0] == "downsample" and float(best[-1]) < 0.05
