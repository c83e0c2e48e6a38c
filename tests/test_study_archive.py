"""The committed study: re-running the table app on each protocol's archived raw files
(docs/results/study/<name>/runs, and the first study's in docs/results/study/first/<name>/runs) gives exactly the committed summary.csv and comparisons.csv,
so every number the verdict quotes can be re-made from the evidence beside it; and, for each protocol
whose verdict is committed (<name>/verdict.json, with its printed report verdict.txt), re-running
scripts/study_verdict.py on that protocol's raw files gives exactly that verdict."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import pytest

from dabi_exp.study.study_verdict import PRIMARY
from dabi_exp.table import main as table_main

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "scripts"))
import study_verdict  # noqa: E402

STUDY = ROOT / "docs" / "results" / "study"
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


VERDICTS = sorted(p.parent for p in STUDY.glob("*/verdict.json"))


@pytest.mark.skipif(not VERDICTS, reason="no verdict committed yet")
@pytest.mark.parametrize("study", VERDICTS, ids=[p.name for p in VERDICTS])
def test_the_committed_verdict_is_remade_exactly_from_the_raw_files(study, tmp_path, capsys):
    committed = json.loads((study / "verdict.json").read_text())
    family = [(row["a"], row["b"]) for row in committed["primary"]]
    args = [str(study / "runs"), "--out", str(tmp_path / "verdict.json"), "--margin", str(committed["margin"])]
    if tuple(family) != PRIMARY:  # the timing study's family of one
        assert len(family) == 1, f"{study.name}/verdict.json: a family is the plan's three or one contrast"
        args += ["--contrast", *family[0]]
    assert study_verdict.main(args) == 0
    printed = capsys.readouterr().out
    assert (tmp_path / "verdict.json").read_text() == (study / "verdict.json").read_text(), \
        f"{study.name}/verdict.json differs from what scripts/study_verdict.py makes of {study.name}/runs"
    if (study / "verdict.txt").is_file():  # the printed report, committed beside it
        report = "".join(line for line in printed.splitlines(keepends=True) if not line.startswith("wrote "))
        assert report == (study / "verdict.txt").read_text(), \
            f"{study.name}/verdict.txt differs from the report scripts/study_verdict.py prints"
