"""Several checkpoints per run: the primary endpoint feeds the tables, all feed the budget curve."""

import csv

import pytest
from test_report_helpers import make_job, results

from dabi_exp.report.aggregate import collect
from dabi_exp.report.checkpoints import has_budget_curve
from dabi_exp.report.render import format_markdown, write_tables
from dabi_exp.formats.results import write_results


def data(method, seed, successes, trials=4, **extra):
    d = results(method, seed, {"foam_ball": [5] * successes + [1] * (trials - successes)})
    d.update(extra)
    return d


def run_with_checkpoints(root, method, seed, by_step: dict[int, int], final_step: int):
    """Primary eval/results.json at ``final_step``; eval/step_N/results.json for the others."""
    job = make_job(root, f"{method}_s{seed}", [f"augment={method}", f"seed={seed}"],
                   data(method, seed, by_step[final_step], checkpoint_step=final_step,
                        steps=final_step, curve=False))
    for step, k in by_step.items():
        if step != final_step:
            write_results(data(method, seed, k, checkpoint_step=step, steps=step, curve=True),
                          job / "eval" / f"step_{step}" / "results.json")
    return job


def test_primary_endpoint_only_in_tables_every_checkpoint_on_the_curve(tmp_path):
    dirs = [run_with_checkpoints(tmp_path, "dabi", s, {100: 0, 200: 2, 300: 4}, 300) for s in (0, 1)]
    dirs += [run_with_checkpoints(tmp_path, "downsample", s, {100: 1, 300: s}, 300) for s in (0, 1)]
    col = collect(dirs)
    assert not col.problems
    assert len(col.runs) == 4  # one primary per run dir
    assert col.cells[("dabi", "foam_ball")].pct["close"] == 100  # the step-300 results only
    assert col.statistics.methods["downsample"].total == 12.5
    assert sorted((p.method, p.seed, p.step, p.successes, p.primary) for p in col.checkpoints) == [
        ("dabi", 0, 100, 0, False), ("dabi", 0, 200, 2, False), ("dabi", 0, 300, 4, True),
        ("dabi", 1, 100, 0, False), ("dabi", 1, 200, 2, False), ("dabi", 1, 300, 4, True),
        ("downsample", 0, 100, 1, False), ("downsample", 0, 300, 0, True),
        ("downsample", 1, 100, 1, False), ("downsample", 1, 300, 1, True),
    ]
    paths = write_tables(col, tmp_path / "out")
    assert paths["budget_png"].read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    with open(paths["budget_csv"], newline="") as f:
        rows = list(csv.DictReader(f))
    assert [(r["method"], r["step"], r["seeds"], r["total"]) for r in rows] == [
        ("downsample", "100", "2", "25"), ("downsample", "300", "2", "12.5"),
        ("dabi", "100", "2", "0"), ("dabi", "200", "2", "50"), ("dabi", "300", "2", "100"),
    ]
    md = format_markdown(col)
    assert "| 300 |" in md  # optimizer steps per method in the summary
    assert "| dabi | 100 | 0: 0, 1: 0 | 0 | 0–0 |" in md and "|  | 300 | 0: 100, 1: 100 | 100 |" in md


def test_no_curve_without_several_steps(tmp_path):
    plain = make_job(tmp_path, "plain", [], data("dabi", 0, 2))  # no step fields at all
    steps_only = make_job(tmp_path, "steps_only", [], data("forward", 0, 2, steps=800))
    col = collect([plain, steps_only])
    assert [(p.method, p.step) for p in col.checkpoints] == [("forward", 800)]  # falls back to steps
    assert not has_budget_curve(col.checkpoints)
    paths = write_tables(col, tmp_path / "out")
    assert "budget_png" not in paths and not (tmp_path / "out" / "budget_curve.png").exists()
    assert "Budget curve" not in paths["md"].read_text()


def test_no_curve_from_seeds_selected_at_different_steps(tmp_path):
    # best-validation checkpoints: one step per run, but a different one per seed
    dirs = [make_job(tmp_path, f"forward_s{s}", [f"seed={s}"],
                     data("forward", s, s, checkpoint_step=step, steps=step))
            for s, step in ((0, 14720), (1, 15720))]
    col = collect(dirs)
    assert sorted(p.step for p in col.checkpoints) == [14720, 15720]
    assert not has_budget_curve(col.checkpoints)
    assert "budget_png" not in write_tables(col, tmp_path / "out")


@pytest.mark.parametrize("bad, message", [
    (lambda d: d.pop("checkpoint_step"), "no 'checkpoint_step'"),
    (lambda d: d.update(checkpoint_step="100"), "'checkpoint_step' must be an integer >= 0"),
    (lambda d: d.update(checkpoint_step=-1), "'checkpoint_step' must be an integer >= 0"),
    (lambda d: d.update(seed=5), "differs from the run's primary"),
    (lambda d: d.update(checkpoint_step=300), "checkpoint_step 300 also in"),
])
def test_bad_checkpoint_results_are_named_and_left_off(tmp_path, bad, message):
    job = run_with_checkpoints(tmp_path, "dabi", 0, {100: 1, 200: 2, 300: 3}, 300)
    path = job / "eval" / "step_100" / "results.json"
    d = data("dabi", 0, 1, checkpoint_step=100)
    bad(d)
    write_results(d, path)
    col = collect([job])
    hits = [p for p in col.problems if message in p]
    assert hits and str(path) in hits[0], col.problems
    assert sorted(p.step for p in col.checkpoints) == [200, 300]  # the primary wins at 300
    assert col.cells[("dabi", "foam_ball")].pct["close"] == 75


def test_invalid_primary_step_field_is_named_but_the_run_still_tabled(tmp_path):
    job = make_job(tmp_path, "j", [], data("dabi", 0, 2, steps=True))
    col = collect([job])
    assert col.cells[("dabi", "foam_ball")].trials == 4
    assert any("'steps' must be an integer >= 0" in p for p in col.problems)
    assert "| dabi | Method 3 | 0: 50 |" in format_markdown(col)


def test_a_copy_of_the_primary_at_its_step_is_no_problem(tmp_path):
    job = run_with_checkpoints(tmp_path, "dabi", 0, {100: 1, 300: 3}, 300)
    write_results(data("dabi", 0, 3, checkpoint_step=300, steps=300),
                  job / "eval" / "step_300" / "results.json")
    col = collect([job])
    assert not col.problems
    assert [(p.step, p.primary) for p in col.checkpoints] == [(100, False), (300, True)]
