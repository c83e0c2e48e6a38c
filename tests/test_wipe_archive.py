"""The wipe task's committed results: re-running the torque ablation's analysis and the table app
on the archived raw files (docs/results/wipe/runs) gives exactly the committed torque_ablation.json
and tables, so every figure docs/wipe.md quotes can be re-made from the evidence beside it."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import pytest

from dabi_exp.table import main as table_main

ROOT = Path(__file__).resolve().parents[1]
WIPE = ROOT / "docs" / "results" / "wipe"
sys.path.insert(0, str(ROOT / "scripts"))
import torque_ablation  # noqa: E402

# each committed table folder and the archived run folders docs/wipe.md says it was made from
TABLES = {
    "torque_ablation": ["downsample_12k", "torque_ablation"],
    "methods": ["downsample_12k", "methods", "replay"],
}


def test_the_committed_contrast_is_remade_exactly(tmp_path, capsys):
    out = tmp_path / "torque_ablation.json"
    assert torque_ablation.main([str(WIPE / "runs"), "--out", str(out)]) == 0
    printed = capsys.readouterr().out
    assert json.loads(out.read_text()) == json.loads((WIPE / "torque_ablation.json").read_text())
    assert "primary, full task" in printed


@pytest.mark.parametrize("table", sorted(TABLES))
def test_the_committed_tables_are_remade_exactly(table, tmp_path, capsys):
    runs = [str(WIPE / "runs" / name) for name in TABLES[table]]
    assert table_main([*runs, "--out", str(tmp_path)]) == 0
    capsys.readouterr()
    for name in ("summary.csv", "comparisons.csv", "table2.csv"):
        assert (tmp_path / name).read_text() == (WIPE / table / name).read_text(), f"{table}/{name}"
