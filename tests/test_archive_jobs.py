"""The study archive keeps what the table app reads and nothing bulky, and the tables made from the
archive equal those made from the sweep."""

from __future__ import annotations

import pytest
from test_report_helpers import make_job, results, write_multirun_yaml

from dabi_exp.study.archive import archive_jobs, restore_jobs
from dabi_exp.table import main as table_main


def _sweep(tmp_path):
    sweep = tmp_path / "sweep"
    write_multirun_yaml(sweep, ["seed=0"])
    for i, (method, reached) in enumerate([("downsample", [0, 1, 5]), ("dabi", [5, 5, 2])]):
        job = make_job(sweep, f"{method}_s0_{i}", [f"augment={method}", "seed=0"],
                       results(method, 0, {"foam_ball": reached, "glue_jar": reached[::-1]}))
        (job / "checkpoints").mkdir()
        (job / "checkpoints" / "last.ckpt").write_bytes(b"\0" * 4096)
        (job / "train.log").write_text("a long log\n")
        (job / "training.json").write_text('{"optimizer_steps": 10}\n')
        (job / "eval" / "step_5").mkdir()
        (job / "eval" / "step_5" / "results.json").write_text((job / "eval" / "results.json").read_text())
    failed = make_job(sweep, "forward_s0_2", ["augment=forward", "seed=0"])
    (failed / ".job_error.txt").write_text("killed by SIGKILL\n")
    return sweep


def test_archive_keeps_results_configs_and_errors_not_checkpoints(tmp_path):
    sweep = _sweep(tmp_path)
    jobs = archive_jobs(sweep, tmp_path / "archive" / "seed0")
    assert sorted(j.dest.name for j in jobs) == ["dabi_s0_1", "downsample_s0_0", "forward_s0_2"]
    assert [j.has_results for j in sorted(jobs, key=lambda j: j.dest.name)] == [True, True, False]
    kept = sorted(p.relative_to(tmp_path / "archive").as_posix()
                  for p in (tmp_path / "archive").rglob("*") if p.is_file())
    assert "seed0/multirun.yaml" in kept
    assert "seed0/dabi_s0_1/eval/step_5/results.json" in kept
    assert "seed0/dabi_s0_1/training.json" in kept
    assert "seed0/forward_s0_2/.job_error.txt" in kept
    assert not any(k.endswith((".ckpt", "train.log")) for k in kept)


def test_tables_from_the_archive_equal_tables_from_the_sweep(tmp_path, capsys):
    sweep = _sweep(tmp_path)
    archive = tmp_path / "archive"
    archive_jobs(sweep, archive / "seed0")
    assert table_main([str(sweep), "--out", str(tmp_path / "from_sweep")]) == 0
    assert table_main([str(archive), "--out", str(tmp_path / "from_archive")]) == 0
    for name in ("summary.csv", "comparisons.csv", "table2.csv"):
        assert (tmp_path / "from_archive" / name).read_text() == (tmp_path / "from_sweep" / name).read_text()
    # the failed job is named from the archive as from the sweep
    md = (tmp_path / "from_archive" / "table2.md").read_text()
    assert "forward_s0_2" in md and "killed by SIGKILL" in md


def test_archiving_again_replaces_a_job(tmp_path):
    sweep = _sweep(tmp_path)
    archive_jobs(sweep, tmp_path / "a")
    (sweep / "dabi_s0_1" / "training.json").write_text('{"optimizer_steps": 20}\n')
    archive_jobs(sweep, tmp_path / "a")
    assert "20" in (tmp_path / "a" / "dabi_s0_1" / "training.json").read_text()


def test_restore_puts_finished_jobs_back_into_a_fresh_sweep_dir(tmp_path):
    sweep = _sweep(tmp_path)
    archive = tmp_path / "archive" / "seed0"
    archive_jobs(sweep, archive)
    fresh = tmp_path / "fresh_clone_sweep"
    restored = restore_jobs(archive, fresh)
    # the two finished jobs come back with every archived record; the failed one is left to rerun
    assert sorted(p.name for p in restored) == ["dabi_s0_1", "downsample_s0_0"]
    assert not (fresh / "forward_s0_2").exists()
    for job in ("dabi_s0_1", "downsample_s0_0"):
        for rel in ("eval/results.json", "eval/step_5/results.json", "training.json", ".hydra/overrides.yaml"):
            assert (fresh / job / rel).read_bytes() == (archive / job / rel).read_bytes()
    assert not list(fresh.rglob("*.ckpt"))
    # a job that finished in the sweep dir is never overwritten
    (fresh / "dabi_s0_1" / "eval" / "results.json").write_text("{}")
    assert [p.name for p in restore_jobs(archive, fresh)] == []
    assert (fresh / "dabi_s0_1" / "eval" / "results.json").read_text() == "{}"


def test_restore_refuses_a_missing_archive(tmp_path):
    with pytest.raises(FileNotFoundError, match="no such archive"):
        restore_jobs(tmp_path / "nowhere", tmp_path / "sweep")


def _set_code_version(job, version, training=None):
    import json

    f = job / "eval" / "results.json"
    data = json.loads(f.read_text())
    data["provenance"] = {"code_version": "0.1.0+git.abc1234",
                          "training": {"code_version": training or "0.1.0+git.abc1234"}}
    data["provenance"]["code_version"] = version
    f.write_text(json.dumps(data))


def test_a_job_that_ran_uncommitted_code_is_not_archived(tmp_path):
    from dabi_exp.study.archive import DirtyJobError

    sweep = _sweep(tmp_path)
    _set_code_version(sweep / "downsample_s0_0", "0.1.0+git.abc1234")
    _set_code_version(sweep / "dabi_s0_1", "0.1.0+git.abc1234", training="0.1.0+git.abc1234-dirty")
    with pytest.raises(DirtyJobError, match=r"dabi_s0_1: 0.1.0\+git.abc1234-dirty"):
        archive_jobs(sweep, tmp_path / "archive")
    assert not (tmp_path / "archive").exists()  # nothing half-archived
    # committed code everywhere: archived; and scratch work may opt out of the check
    _set_code_version(sweep / "dabi_s0_1", "0.1.0+git.abc1234")
    assert len(archive_jobs(sweep, tmp_path / "archive")) == 3
    _set_code_version(sweep / "dabi_s0_1", "0.1.0+git.abc1234-dirty")
    assert len(archive_jobs(sweep, tmp_path / "scratch", allow_dirty=True)) == 3
