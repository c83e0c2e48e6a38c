"""scripts/run_study.py: seed by seed, each seed archived and costed, tables re-made from the
archive, finished seeds skipped on a rerun (the sweep itself is replaced by hand-made jobs)."""

from __future__ import annotations

import csv
import importlib.util
from pathlib import Path

import pytest
from test_report_helpers import make_job, results

SCRIPT = Path(__file__).resolve().parents[1] / "scripts" / "run_study.py"


@pytest.fixture(autouse=True)
def committed_checkout(monkeypatch):
    """These tests run in whatever checkout holds them; the study sees a committed one."""
    from dabi_exp.util import provenance

    monkeypatch.setattr(provenance, "code_version", lambda: "0.1.0+git.abc1234")


def load_script():
    spec = importlib.util.spec_from_file_location("run_study", SCRIPT)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_seeds_are_archived_costed_tabled_and_skipped_when_done(tmp_path):
    rs = load_script()
    calls = []

    def fake_sweep(protocol, seed, sweep_dir, overrides):
        calls.append((protocol, seed, tuple(overrides)))
        for i, (method, reached) in enumerate([("downsample", [0, 5]), ("dabi", [5, 5])]):
            job = make_job(sweep_dir, f"{method}_s{seed}_{i}", [f"augment={method}", f"seed={seed}"],
                           results(method, seed, {"foam_ball": reached}))
            (job / "checkpoints").mkdir(exist_ok=True)
            (job / "checkpoints" / "last.ckpt").write_bytes(b"\0" * 64)
        return 0, 12.0, 20.0

    rs.run_seed = fake_sweep
    out, sweeps = tmp_path / "study", tmp_path / "sweeps"
    assert rs.main(["table2_x", "--seeds", "0", "1", "--out", str(out), "--sweeps", str(sweeps),
                    "--set", "a=1"]) == 0
    assert calls == [("table2_x", 0, ("a=1",)), ("table2_x", 1, ("a=1",))]
    with open(out / "table2_x" / "cost.csv", newline="") as f:
        cost = list(csv.DictReader(f))
    assert [(r["seed"], r["jobs"], r["tabled"], r["returncode"]) for r in cost] == \
        [("0", "2", "2", "0"), ("1", "2", "2", "0")]
    study = out / "table2_x"
    assert (study / "runs" / "seed1" / "dabi_s1_1" / "eval" / "results.json").is_file()
    assert not list(study.rglob("*.ckpt"))
    summary = (study / "summary.csv").read_text()
    assert "dabi" in summary and "downsample" in summary
    # a rerun skips both seeds; --force reruns the one asked for
    rs.main(["table2_x", "--seeds", "0", "1", "--out", str(out), "--sweeps", str(sweeps)])
    assert len(calls) == 2
    rs.main(["table2_x", "--seeds", "1", "--out", str(out), "--sweeps", str(sweeps), "--force"])
    assert len(calls) == 3 and calls[-1][1] == 1


def test_a_failed_seed_is_recorded_and_not_skipped(tmp_path):
    rs = load_script()
    calls = []

    def failing(protocol, seed, sweep_dir, overrides):
        calls.append(seed)
        make_job(sweep_dir, f"dabi_s{seed}_0", ["augment=dabi", f"seed={seed}"])  # no results
        return 1, 5.0, 5.0

    rs.run_seed = failing
    args = ["table2_x", "--seeds", "0", "--out", str(tmp_path / "o"), "--sweeps", str(tmp_path / "s")]
    rs.main(args)
    rs.main(args)
    assert calls == [0, 0]
    with open(tmp_path / "o" / "table2_x" / "cost.csv", newline="") as f:
        (row,) = list(csv.DictReader(f))
    assert (row["returncode"], row["tabled"]) == ("1", "0")
    # the second attempt's row carries the first one's time: CPU spent on the study never drops out
    assert (row["wall_s"], row["cpu_s"]) == ("10", "10")


def test_a_seed_in_parts_costs_each_part_and_the_whole_run_skips_none_of_its_own(tmp_path):
    rs = load_script()
    calls = []

    def fake_sweep(protocol, seed, sweep_dir, overrides):
        calls.append(tuple(overrides))
        methods = [o.split("=", 1)[1] for o in overrides if o.startswith("hydra.sweeper.params.augment=")]
        chosen = methods[0].strip("'").split(",") if methods else ["downsample", "forward", "dabi"]
        for i, method in enumerate(chosen):
            make_job(sweep_dir, f"{method}_s{seed}_{i}", [f"augment={method}", f"seed={seed}"],
                     results(method, seed, {"foam_ball": [5, 5]}))
        return 0, 10.0 * len(chosen), 20.0 * len(chosen)

    rs.run_seed = fake_sweep
    rs.sweep_methods = lambda protocol, overrides: ["downsample", "forward", "dabi"]
    args = ["table2_x", "--seeds", "0", "--out", str(tmp_path / "o"), "--sweeps", str(tmp_path / "s")]
    # a part must open the sweep's method list, in order
    with pytest.raises(SystemExit, match="first methods of the sweep"):
        rs.main([*args, "--methods", "forward"])
    assert calls == []
    assert rs.main([*args, "--methods", "downsample", "forward"]) == 0
    assert calls == [("hydra.sweeper.params.augment='downsample,forward'",)]
    rs.main([*args, "--methods", "downsample", "forward"])  # done: skipped
    assert len(calls) == 1
    rs.main(args)  # the whole seed still runs (its sweep skips the finished jobs)
    assert calls[-1] == ()
    with open(tmp_path / "o" / "table2_x" / "cost.csv", newline="") as f:
        cost = list(csv.DictReader(f))
    assert [(r["part"], r["wall_s"], r["cpu_s"], r["jobs"]) for r in cost] == \
        [("downsample forward", "20", "40", "2"), ("all", "30", "60", "3")]
    rs.main(args)
    assert len(calls) == 2


def test_a_fresh_clone_restores_the_archived_part_so_the_sweep_skips_it(tmp_path):
    """Parts of a seed run in different sessions, each in a fresh clone without outputs/: the
    rest of the seed must find the first part's finished jobs in its sweep dir, not train them."""
    import shutil

    rs = load_script()
    seen = []

    def fake_sweep(protocol, seed, sweep_dir, overrides):
        seen.append(sorted(p.parent.parent.name for p in Path(sweep_dir).glob("*/eval/results.json")))
        methods = [o.split("=", 1)[1] for o in overrides if o.startswith("hydra.sweeper.params.augment=")]
        chosen = methods[0].strip("'").split(",") if methods else ["downsample", "forward", "dabi"]
        for i, method in enumerate(chosen):
            if not (Path(sweep_dir) / f"{method}_s{seed}_{i}" / "eval" / "results.json").is_file():
                make_job(sweep_dir, f"{method}_s{seed}_{i}", [f"augment={method}", f"seed={seed}"],
                         results(method, seed, {"foam_ball": [5, 5]}))
        return 0, 1.0, 1.0

    rs.run_seed = fake_sweep
    rs.sweep_methods = lambda protocol, overrides: ["downsample", "forward", "dabi"]
    sweeps = tmp_path / "s"
    args = ["table2_x", "--seeds", "0", "--out", str(tmp_path / "o"), "--sweeps", str(sweeps)]
    rs.main([*args, "--methods", "downsample", "forward"])
    shutil.rmtree(sweeps)  # the next session's clone
    rs.main(args)
    assert seen == [[], ["downsample_s0_0", "forward_s0_1"]]
    runs = tmp_path / "o" / "table2_x" / "runs" / "seed0"
    assert sorted(p.name for p in runs.iterdir() if p.is_dir()) == ["dabi_s0_2", "downsample_s0_0", "forward_s0_1"]
    # --force restores nothing
    shutil.rmtree(sweeps)
    rs.main([*args, "--force"])
    assert seen[-1] == []


def test_a_checkout_with_uncommitted_changes_is_refused_before_any_job(tmp_path, monkeypatch):
    from dabi_exp.util import provenance

    rs = load_script()
    calls = []
    rs.run_seed = lambda *a: calls.append(a) or (0, 0.0, 0.0)
    monkeypatch.setattr(provenance, "code_version", lambda: "0.1.0+git.abc1234-dirty")
    with pytest.raises(SystemExit, match="uncommitted changes"):
        rs.main(["table2_x", "--seeds", "0", "--out", str(tmp_path / "study"), "--sweeps", str(tmp_path / "s")])
    assert calls == [] and not (tmp_path / "study").exists()


def test_runs_side_by_side_archive_one_at_a_time_and_keep_every_row(tmp_path):
    import threading
    import time

    from dabi_exp.run.sweep_lock import acquire

    rs = load_script()

    def fake_sweep(protocol, seed, sweep_dir, overrides):
        make_job(sweep_dir, f"dabi_s{seed}_0", ["augment=dabi", f"seed={seed}"],
                 results("dabi", seed, {"foam_ball": [seed % 2, 5]}))
        return 0, 1.0, 2.0

    rs.run_seed = fake_sweep
    out, sweeps = tmp_path / "study", tmp_path / "sweeps"
    cost = out / "table2_x" / "cost.csv"

    def run(seeds):
        rs.main(["table2_x", "--seeds", *map(str, seeds), "--out", str(out), "--sweeps", str(sweeps)])

    # another run holds the study's archive lock: this one's seed is swept but waits to archive
    held = acquire(sweeps / "table2_x")
    waiting = threading.Thread(target=run, args=([0],))
    waiting.start()
    time.sleep(1.0)
    assert waiting.is_alive() and not cost.exists()
    held.close()
    waiting.join(timeout=120)
    assert not waiting.is_alive() and cost.is_file()
    # two runs at once, each with its own seeds: no cost row and no archived job is lost
    both = [threading.Thread(target=run, args=(seeds,)) for seeds in ([1, 3], [2, 4])]
    for t in both:
        t.start()
    for t in both:
        t.join(timeout=300)
    with open(cost, newline="") as f:
        assert sorted(int(r["seed"]) for r in csv.DictReader(f)) == [0, 1, 2, 3, 4]
    assert sorted(p.name for p in (out / "table2_x" / "runs").iterdir()) == [f"seed{s}" for s in range(5)]
    assert (out / "table2_x" / "summary.csv").read_text().count("dabi") >= 1


def test_on_slurm_a_seed_costs_what_its_jobs_record(tmp_path):
    """Under hydra/launcher=slurm* the jobs are not this process's children: the seed's CPU is the
    sum of the jobs' own cost records (training + evaluation), for the jobs this run finished."""
    import json
    import os

    rs = load_script()
    assert rs.on_slurm(["a=1", "hydra/launcher=slurm_cpu"]) and not rs.on_slurm(["hydra/launcher=local"])

    def fake_sweep(protocol, seed, sweep_dir, overrides):
        old = make_job(sweep_dir, f"forward_s{seed}_0", [f"augment=forward", f"seed={seed}"],
                       results("forward", seed, {"foam_ball": [5, 5]}))
        (old / "training.json").write_text(json.dumps({"cpu_seconds": 999.0}))
        for path in (old / "training.json", old / "eval" / "results.json"):  # found finished: not this run's
            os.utime(path, (1, 1))
        job = make_job(sweep_dir, f"dabi_s{seed}_1", [f"augment=dabi", f"seed={seed}"],
                       {**results("dabi", seed, {"foam_ball": [5, 5]}), "timing": {"cpu_seconds": 30.5}})
        (job / "training.json").write_text(json.dumps({"cpu_seconds": 100.0}))
        return 0, 12.0, 0.4  # the submitting process itself barely spends any CPU

    rs.run_seed = fake_sweep
    out = tmp_path / "study"
    assert rs.main(["table2_x", "--seeds", "0", "--out", str(out), "--sweeps", str(tmp_path / "sweeps"),
                    "--set", "hydra/launcher=slurm_cpu"]) == 0
    with open(out / "table2_x" / "cost.csv", newline="") as f:
        cost = list(csv.DictReader(f))
    assert [(r["seed"], r["cpu_s"]) for r in cost] == [("0", "130")]
