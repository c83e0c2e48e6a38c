import math

import pytest
from test_report_helpers import make_job, make_sweep, results

from dabi_exp.tasks.put_in_drawer.objects import ALL_OBJECTS, TRAINED_OBJECTS, UNTRAINED_OBJECTS
from dabi_exp.report.aggregate import build_collection, collect, wilson_interval
from dabi_exp.report.paper import PAPER_COLUMNS, PAPER_TABLE2, paper_row


def test_wilson_interval_matches_hand_computed_value():
    # 14 / 20 at 95 %: p = .7, z = 1.96 -> centre .66777, half-width .18675
    lo, hi = wilson_interval(14, 20)
    assert lo == pytest.approx(0.48102, abs=2e-4)
    assert hi == pytest.approx(0.85452, abs=2e-4)
    assert wilson_interval(0, 5)[0] == 0.0 and wilson_interval(5, 5)[1] == 1.0
    lo, hi = wilson_interval(5, 5)  # 5/5: lower bound n/(n+z^2)
    assert lo == pytest.approx(5 / (5 + 1.959963984540054**2))


def test_numbers_from_a_sweep_with_two_seeds(tmp_path):
    col = collect([make_sweep(tmp_path)])
    assert col.methods == ["dabi", "my_aug"]
    assert len(col.runs) == 3

    foam = col.cells[("dabi", "foam_ball")]
    assert foam.trials == 10 and foam.trained
    assert foam.pct == {"open": 100, "pick": 100, "move": 70, "place": 60, "close": 60}
    assert foam.total == 60
    assert sorted(foam.seeds) == [0, 1]
    assert foam.mean["close"] == pytest.approx(60)
    assert foam.std["close"] == pytest.approx(math.sqrt(2 * 20**2))  # seeds 80 and 40, ddof=1
    assert foam.std["open"] == 0

    cap = col.cells[("dabi", "bottle_cap")]
    assert not cap.trained
    assert cap.pct == {"open": 90, "pick": 80, "move": 80, "place": 80, "close": 80}

    assert col.objects("dabi") == ["foam_ball", "bottle_cap"]
    assert col.groups[("dabi", "trained")].pct["close"] == 60
    assert col.groups[("dabi", "untrained")].pct["close"] == 80
    g_all = col.groups[("dabi", "all")]
    assert g_all.pct["close"] == 70
    assert g_all.mean["close"] == 70 and g_all.std["close"] == 0  # seeds: (80+60)/2, (40+100)/2
    assert g_all.paper["close"] == 100  # Method 3 is 100 on both objects

    s = col.summaries["dabi"]
    assert (s.trials, s.successes, s.seeds) == (20, 14, [0, 1])
    assert s.total_pct == 70
    assert s.ci_low_pct == pytest.approx(48.102, abs=0.02)
    assert s.ci_high_pct == pytest.approx(85.452, abs=0.02)
    assert s.paper_total_pct == 100

    mine = col.cells[("my_aug", "red_bouncy")]
    assert mine.pct == {"open": 100, "pick": 80, "move": 60, "place": 40, "close": 20}
    assert mine.std["close"] is None  # one seed
    assert mine.paper() is None
    assert col.summaries["my_aug"].paper_total_pct is None


def test_failed_invalid_and_missing_jobs_are_named(tmp_path):
    col = collect([make_sweep(tmp_path)])
    text = "\n".join(col.problems)
    assert len(col.problems) == 3, text
    crashed = [p for p in col.problems if "my_aug_s1_3" in p]
    assert crashed and "no eval/results.json" in crashed[0] and "augment=my_aug seed=1" in crashed[0]
    invalid = [p for p in col.problems if "downsample_s0_4" in p]
    assert invalid and "invalid results" in invalid[0] and "teapot" in invalid[0]
    missing = [p for p in col.problems if "augment=downsample seed=1" in p]
    assert missing and "no job dir" in missing[0]


def test_run_dirs_results_files_and_missing_dirs(tmp_path):
    job = make_job(tmp_path, "run", ["augment=forward"], results("forward", 7, {"glue_jar": [5, 0]}))
    ckpt_only = make_job(tmp_path, "trained_only", ["augment=forward", "seed=8"])
    (ckpt_only / "checkpoints").mkdir()
    (ckpt_only / "checkpoints" / "last.ckpt").write_bytes(b"x")
    col = collect([job, job / "eval" / "results.json", ckpt_only, tmp_path / "nope"])
    assert len(col.runs) == 1  # the same results.json given twice counts once
    assert col.cells[("forward", "glue_jar")].pct["close"] == 50
    assert any("trained_only" in p and "last.ckpt exists" in p for p in col.problems)
    assert any("nope: does not exist" in p for p in col.problems)
    empty = tmp_path / "empty"
    empty.mkdir()
    col = collect([empty])
    assert col.empty and "neither a run dir" in col.problems[0]


def test_eval_disabled_job_says_so(tmp_path):
    job = make_job(tmp_path, "j", ["eval.enabled=false"])
    (job / "config_resolved.yaml").write_text("eval:\n  enabled: false\n")
    col = collect([job])
    assert col.empty and "eval.enabled=false" in col.problems[0]


def test_duplicate_method_seed_is_noted(tmp_path):
    a = make_job(tmp_path, "a", [], results("dabi", 0, {"foam_ball": [5]}))
    b = make_job(tmp_path, "b", [], results("dabi", 0, {"foam_ball": [0]}))
    col = collect([a, b])
    assert col.cells[("dabi", "foam_ball")].trials == 2
    assert any("separate replicates" in p for p in col.problems)


def test_paper_table_transcription():
    assert set(PAPER_TABLE2) == {"downsample", "forward", "dabi"}
    for rows in PAPER_TABLE2.values():
        assert tuple(rows) == ALL_OBJECTS
        for row in rows.values():
            assert tuple(row) == PAPER_COLUMNS
            values = [row[c] for c in PAPER_COLUMNS[:5]]
            assert values == sorted(values, reverse=True)  # cumulative
            assert row["total"] == row["close"]
            assert all(v % 20 == 0 for v in values)  # 5 trials
    assert paper_row("downsample", "foam_ball") == dict(
        zip(PAPER_COLUMNS, (60, 40, 40, 40, 40, 40)))
    assert paper_row("downsample", "table_tennis")["open"] == 40
    assert paper_row("downsample", "glue_jar")["close"] == 40
    assert paper_row("forward", "black_bouncy")["open"] == 100
    assert paper_row("forward", "black_bouncy")["pick"] == 80
    assert [paper_row("forward", o)["total"] for o in ALL_OBJECTS] == [100, 60, 80, 80, 80, 40, 80, 40]
    assert [paper_row("dabi", o)["total"] for o in ALL_OBJECTS] == [100, 80, 100, 80, 100, 100, 100, 100]
    assert paper_row("my_aug", "foam_ball") is None


def test_build_collection_groups_follow_objects_module(tmp_path):
    per_object = {o: [5] for o in ALL_OBJECTS}
    col = build_collection([])
    assert col.empty and col.methods == []
    job = make_job(tmp_path, "all", [], results("nearest", 0, per_object))
    col = collect([job])
    assert col.objects("nearest", "trained") == list(TRAINED_OBJECTS)
    assert col.objects("nearest", "untrained") == list(UNTRAINED_OBJECTS)
