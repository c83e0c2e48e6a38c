"""Job discovery: the jobs a sweep should have are worked out from multirun.yaml with Hydra's
public override parser, and agree with what Hydra's basic sweeper launches."""

import pytest
import yaml

from dabi_exp.report.discovery import _expected_jobs


def write_multirun(sweep, params, task):
    sweep.mkdir(parents=True, exist_ok=True)
    cfg = {"hydra": {"sweeper": {"_target_": "hydra._internal.core_plugins.basic_sweeper.BasicSweeper",
                                 "max_batch_size": None, "params": params},
                     "overrides": {"task": task}}}
    (sweep / "multirun.yaml").write_text(yaml.safe_dump(cfg))


@pytest.mark.parametrize("params,task", [
    (None, ["augment=dabi,forward", "seed=0,1,2"]),
    ({"augment": "downsample,forward,dabi"}, ["seed=0,1", "trainer.max_steps=40"]),
    ({"augment": "downsample,forward"}, ["augment=dabi"]),  # a command-line override wins
    (None, ["eval.objects=[foam_ball,glue_jar]", "seed=choice(3,4)"]),
    (None, ["seed=range(0,3)", "augment=dabi"]),
])
def test_expected_jobs_match_the_basic_sweeper(tmp_path, params, task):
    # Hydra's own (private) sweeper as the oracle, only here in the test.
    from hydra._internal.core_plugins.basic_sweeper import BasicSweeper
    from hydra.core.override_parser.overrides_parser import OverridesParser

    write_multirun(tmp_path, params, task)
    args = [f"{k}={v}" for k, v in (params or {}).items()] + task
    oracle = BasicSweeper.split_arguments(OverridesParser.create().parse_overrides(args), None)
    assert _expected_jobs(tmp_path) == [list(job) for batch in oracle for job in batch]


def test_expected_jobs_unknown_for_other_sweepers_and_intervals(tmp_path):
    write_multirun(tmp_path / "a", None, ["model.lr=interval(0.1,0.2)"])
    assert _expected_jobs(tmp_path / "a") is None
    (tmp_path / "b").mkdir()
    (tmp_path / "b" / "multirun.yaml").write_text(
        "hydra:\n  sweeper:\n    _target_: hydra_plugins.optuna.OptunaSweeper\n")
    assert _expected_jobs(tmp_path / "b") is None
    assert _expected_jobs(tmp_path / "missing") is None


def test_a_failed_jobs_error_file_is_named_in_the_problems(tmp_path):
    from dabi_exp.run.job_process import JOB_ERROR_NAME  # the job process writes where discovery reads
    from dabi_exp.report.aggregate import collect

    job = tmp_path / "sweep" / "dabi_s0_0"
    (job / ".hydra").mkdir(parents=True)
    (job / ".hydra" / "overrides.yaml").write_text("- augment=dabi\n")
    (job / JOB_ERROR_NAME).write_text("ValueError: model.chunk_size must be an integer >= 1, got 0\n")
    (problem,) = collect([tmp_path / "sweep"]).problems
    assert "the job failed: ValueError: model.chunk_size must be an integer >= 1" in problem
