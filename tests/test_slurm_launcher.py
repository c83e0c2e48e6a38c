"""The Slurm launcher's driver-side logic without a cluster: how it reads a job's end (result,
requeue, cancel), what a job reads of its own requeue, and the config it composes. The same paths
against a real scheduler: tests/test_slurm_cluster.py."""

from __future__ import annotations

import pickle
import subprocess
from pathlib import Path
from types import SimpleNamespace

import pytest

pytest.importorskip("hydra_plugins.hydra_submitit_launcher")

from dabi_exp.run import slurm_job, slurm_launcher
from dabi_exp.util.threads import machine_cores


class FakeJob:
    """What wait_for_jobs reads of a submitit job: its id, its result pickle, its results()."""

    def __init__(self, tmp: Path, job_id: str):
        self.job_id = job_id
        self.paths = SimpleNamespace(result_pickle=tmp / f"{job_id}_result.pkl", stderr=tmp / f"{job_id}.err")

    def finish(self, value):
        self.paths.result_pickle.write_bytes(pickle.dumps(value))

    def results(self):
        import submitit

        value = pickle.loads(self.paths.result_pickle.read_bytes())
        if isinstance(value, Exception):
            raise submitit.core.utils.FailedJobError(f"Traceback ...\n{type(value).__name__}: {value}")
        return [value]


def test_a_job_that_goes_back_to_pending_is_waited_for(tmp_path, monkeypatch, caplog):
    done, requeued = FakeJob(tmp_path, "7_0"), FakeJob(tmp_path, "7_1")
    done.finish("ok0")
    # 7_1 looks ended once (the instant of its requeue), then pending, running, and then finishes
    answers = iter([{"7_1": "COMPLETING"}, {"7_1": "PENDING"}, {"7_1": "RUNNING"}])

    def states(ids):
        try:
            return next(answers)
        except StopIteration:
            requeued.finish("ok1")
            return {"7_1": "RUNNING"}

    monkeypatch.setattr(slurm_launcher, "slurm_states", states)
    monkeypatch.setattr(slurm_launcher.time, "sleep", lambda s: None)
    with caplog.at_level("INFO", logger=slurm_launcher.__name__):
        assert slurm_launcher.wait_for_jobs([done, requeued], poll_s=0, grace_s=0) == ["ok0", "ok1"]
    said = [r.getMessage() for r in caplog.records]
    assert "Slurm job 7_1 was requeued (COMPLETING -> PENDING); waiting for it to run again" in said
    assert "Slurm job 7_1 has ended (2 of 2)" in said


def test_a_cancelled_job_and_a_failed_one_end_without_a_result(tmp_path, monkeypatch):
    cancelled, failed = FakeJob(tmp_path, "8_0"), FakeJob(tmp_path, "8_1")
    failed.finish(RuntimeError("JobPreempted: Slurm job 8_1 was stopped and not requeued"))
    monkeypatch.setattr(slurm_launcher, "slurm_states", lambda ids: {"8_0": "CANCELLED by 0"})
    monkeypatch.setattr(slurm_launcher.time, "sleep", lambda s: None)
    assert slurm_launcher.wait_for_jobs([cancelled, failed], poll_s=0, grace_s=0) == [None, None]
    assert cancelled._final_state == "CANCELLED"
    assert failed._error.endswith("Slurm job 8_1 was stopped and not requeued")


def test_a_job_waiting_on_a_drained_node_is_named_while_the_sweep_waits(tmp_path, monkeypatch, caplog):
    job = FakeJob(tmp_path, "6_0")
    clock = iter(range(0, 10000, 100))
    answers = iter([{"6_0": "PENDING ReqNodeNotAvail, UnavailableNodes:vm"}] * 12)

    def states(ids):
        try:
            return next(answers)
        except StopIteration:  # the node was resumed: it ran
            job.finish("ok")
            return {"6_0": "COMPLETED None"}

    monkeypatch.setattr(slurm_launcher.time, "monotonic", lambda: float(next(clock)))
    monkeypatch.setattr(slurm_launcher.time, "sleep", lambda s: None)
    monkeypatch.setattr(slurm_launcher, "slurm_states", states)
    with caplog.at_level("WARNING", logger=slurm_launcher.__name__):
        assert slurm_launcher.wait_for_jobs([job], poll_s=0, grace_s=0) == ["ok"]
    said = [r.getMessage() for r in caplog.records if "cannot start now" in r.getMessage()]
    assert said and "6_0 (ReqNodeNotAvail, UnavailableNodes:vm)" in said[0] and "state=resume" in said[0]


def test_a_job_slurm_forgot_counts_as_ended_only_after_the_grace_time(tmp_path, monkeypatch):
    job = FakeJob(tmp_path, "9_0")
    clock = iter(range(0, 1000, 10))
    monkeypatch.setattr(slurm_launcher.time, "monotonic", lambda: float(next(clock)))
    monkeypatch.setattr(slurm_launcher.time, "sleep", lambda s: None)
    monkeypatch.setattr(slurm_launcher, "slurm_states", lambda ids: {})
    assert slurm_launcher.wait_for_jobs([job], poll_s=0, grace_s=30) == [None]
    assert job._final_state == "GONE"


def test_squeue_failing_is_an_error_and_its_states_are_parsed(monkeypatch):
    def fake_run(cmd, **kw):
        assert cmd[0] == "squeue" and "--jobs=3_0,4" in cmd
        return subprocess.CompletedProcess(cmd, 0, stdout="3_0|RUNNING|None\n4|pending|ReqNodeNotAvail\n", stderr="")

    monkeypatch.setattr(subprocess, "run", fake_run)
    assert slurm_launcher.slurm_states(["3_0", "4"]) == {"3_0": "RUNNING None", "4": "PENDING ReqNodeNotAvail"}
    monkeypatch.setattr(subprocess, "run", lambda cmd, **kw: subprocess.CompletedProcess(
        cmd, 1, stdout="", stderr="slurm_load_jobs error: Unable to contact slurm controller"))
    with pytest.raises(subprocess.SubprocessError, match="Unable to contact"):
        slurm_launcher.slurm_states(["3_0"])


@pytest.mark.parametrize("restarts, started_with, requeued", [("1", "0", True), ("0", None, False),
                                                             ("2", "2", False), (None, "0", False)])
def test_a_job_knows_it_was_requeued_by_its_restart_count(monkeypatch, restarts, started_with, requeued):
    monkeypatch.setenv("SLURM_JOB_ID", "12")
    if started_with is None:
        monkeypatch.delenv("SLURM_RESTART_COUNT", raising=False)
    else:
        monkeypatch.setenv("SLURM_RESTART_COUNT", started_with)
    monkeypatch.setattr(slurm_job, "job_field", lambda job_id, name: restarts if name == "Restarts" else None)
    assert slurm_job.requeued_by_slurm() is requeued


def test_an_array_task_is_named_as_squeue_names_it(monkeypatch):
    monkeypatch.setenv("SLURM_JOB_ID", "17")
    monkeypatch.setenv("SLURM_ARRAY_JOB_ID", "12")
    monkeypatch.setenv("SLURM_ARRAY_TASK_ID", "3")
    assert slurm_job.shown_job_id() == "12_3" and slurm_job.slurm_job_id() == "17"
    monkeypatch.delenv("SLURM_ARRAY_TASK_ID")
    assert slurm_job.shown_job_id() == "17"


def test_outside_slurm_nothing_was_requeued(monkeypatch):
    monkeypatch.delenv("SLURM_JOB_ID", raising=False)
    assert slurm_job.slurm_job_id() is None and slurm_job.requeued_by_slurm() is False


def test_a_slurm_job_uses_no_more_cores_than_it_was_given(monkeypatch):
    monkeypatch.delenv("SLURM_CPUS_PER_TASK", raising=False)
    free = machine_cores()
    monkeypatch.setenv("SLURM_CPUS_PER_TASK", "1")
    assert machine_cores() == 1
    monkeypatch.setenv("SLURM_CPUS_PER_TASK", "")
    assert machine_cores() == free


def test_the_cpu_launcher_config_composes_without_a_gpu_and_without_hydra_set():
    from hydra import compose, initialize_config_dir

    from dabi_exp.util.config_dir import CONF_DIR

    with initialize_config_dir(config_dir=str(CONF_DIR), version_base="1.3"):
        cfg = compose("config", overrides=["experiment=table2_smoke", "hydra/launcher=slurm_cpu"],
                      return_hydra_config=True)
    launcher = cfg.hydra.launcher
    assert launcher._target_ == "hydra_plugins.dabi_exp_launcher.slurm.SlurmLauncher"
    assert launcher.gpus_per_node == 0 and launcher.cpus_per_task >= 1
    assert list(launcher.setup) == []  # nothing that needs ${hydra:...} at instantiation (issue 65)
    from hydra.core.plugins import Plugins
    from hydra.plugins.launcher import Launcher

    assert any(c.__module__ == "hydra_plugins.dabi_exp_launcher.slurm" for c in Plugins.instance().discover(Launcher))
