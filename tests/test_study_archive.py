"""The committed study: re-running the table app on each protocol's archived raw files
(docs/results/study/<name>/runs, and the first study's in docs/results/study/first/<name>/runs) gives exactly the committed summary.csv and comparisons.csv,
so every number the verdict quotes can be re-made from the evidence beside it."""

from __future__ import annotations

from pathlib import Path

import pytest

from dabi_exp.table import main as table_main

STUDY = Path(__file__).resolve().parents[1] / "docs" / "results" / "study"
ARCHIVES = sorted(p.parent for pattern in ("*/runs", "first/*/runs") for p in STUDY.glob(pattern)
                  if (p.parent / "summary.csv").is_file())


@pytest.mark.skipif(not ARCHIVES, reason="no study archive committed yet")
@pytest.mark.parametrize("study", ARCHIVES, ids=[str(p.relative_to(STUDY)) for p in ARCHIVES])
def test_the_committed_tables_are_remade_exactly_from_the_raw_files(study, tmp_path, capsys):
    assert table_main([str(study / "runs"), "--out", str(tmp_path)]) == 0
    capsys.readouterr()
    for name in ("summary.csv", "comparisons.csv", "table2.csv"):
        assert (tmp_path / name).read_text() == (study / name).read_text(), \
            f"{study.name}/{name} differs from what the table app makes of {study.name}/runs"
