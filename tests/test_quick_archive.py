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
    for name in ("summary.csv", "comparisons.csv", "table2.csv"):
        assert (tmp_path / name).read_text() == (QUICK / name).read_text(), name
    totals = {line.split(",")[0]: float(line.split(",")[3])
              for line in (QUICK / "summary.csv").read_text().splitlines()[1:]}
    # the README's figures: 7, 6 and 2 of 24 trials
    assert {k: round(v, 1) for k, v in totals.items()} == {"downsample": 29.2, "dabi": 25.0, "replay": 8.3}
