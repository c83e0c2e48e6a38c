"""scripts/calibration_summary.py: one row per run and per curve checkpoint, from archived files."""

from __future__ import annotations

import sys
from pathlib import Path

from test_report_helpers import make_job, results

from dabi_exp.formats.results import write_results

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "scripts"))
import calibration_summary  # noqa: E402


def test_rows_per_run_and_curve_step(tmp_path, capsys):
    runs = tmp_path / "runs"
    last = {**results("downsample", 0, {"foam_ball": [5, 1, 2, 0]}), "steps": 16000}
    job = make_job(runs, "long", ["experiment=table2_equal", "augment=downsample",
                                  "trainer.max_steps=16000", "threads=1"], last)
    write_results({**results("downsample", 0, {"foam_ball": [0, 0, 1, 1]}), "steps": 8000},
                  job / "eval" / "step_8000" / "results.json")
    make_job(runs, "floor", ["augment=replay"], results("replay", 0, {"foam_ball": [5, 5, 0, 0]}))

    rows = {r["run"]: r for r in calibration_summary.rows(runs)}
    assert list(rows) == ["floor", "long", "long@8000"]  # a run, then its curve points by step
    assert rows["long"]["steps"] == 16000 and rows["long@8000"]["steps"] == 8000
    assert rows["long"]["success"]["open"] == 75.0 and rows["long"]["success"]["close"] == 25.0
    assert rows["long@8000"]["success"]["open"] == 50.0 and rows["long@8000"]["success"]["pick"] == 0.0
    assert rows["floor"]["success"]["close"] == 50.0
    # the overrides every calibration run shares are left out of the row
    assert rows["long"]["overrides"] == ["augment=downsample", "trainer.max_steps=16000"]

    assert calibration_summary.main([str(runs)]) == 0
    out = capsys.readouterr().out
    assert "| long@8000 | downsample | 8000 | 4 | 50.0 | 0.0 |" in out


def test_no_runs_is_an_error(tmp_path, capsys):
    assert calibration_summary.main([str(tmp_path)]) == 2
    assert "no */eval/results.json" in capsys.readouterr().err
