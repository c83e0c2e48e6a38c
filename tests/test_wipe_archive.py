"""The wipe task's committed torque ablation: re-running its analysis and the table app on the
archived raw files (docs/results/wipe/runs) gives exactly the committed torque_ablation.json and
per-patch tables, so every figure docs/wipe.md quotes can be re-made from the evidence beside it."""

from __future__ import annotations

import importlib.util
import json
from pathlib import Path

import pytest

from dabi_exp.table import main as table_main

WIPE = Path(__file__).resolve().parents[1] / "docs" / "results" / "wipe"
RESULT = WIPE / "torque_ablation.json"
pytestmark = pytest.mark.skipif(not RESULT.is_file(), reason="no torque ablation committed yet")


def _analysis():
    path = WIPE.parents[2] / "scripts" / "torque_ablation.py"
    spec = importlib.util.spec_from_file_location("torque_ablation", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_the_committed_contrast_is_remade_exactly(tmp_path, capsys):
    out = tmp_path / "torque_ablation.json"
    assert _analysis().main([str(WIPE / "runs"), "--out", str(out)]) == 0
    printed = capsys.readouterr().out
    assert json.loads(out.read_text()) == json.loads(RESULT.read_text())
    assert "primary, full task" in printed


def test_the_committed_per_patch_tables_are_remade_exactly(tmp_path, capsys):
    runs = [WIPE / "runs" / "downsample_12k", WIPE / "runs" / "torque_ablation"]
    assert table_main([*map(str, runs), "--out", str(tmp_path)]) == 0
    capsys.readouterr()
    for name in ("summary.csv", "comparisons.csv", "table2.csv"):
        assert (tmp_path / name).read_text() == (WIPE / "torque_ablation" / name).read_text(), name
