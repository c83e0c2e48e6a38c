"""``hydra/launcher=slurm`` and ``slurm_cpu``: Hydra's submitit Slurm launcher, with what a sweep on
a real cluster needs around it.

The plugin's launcher submits every job of the sweep and then reads each job's result in turn;
the first job that ends without a result (cancelled while pending, killed, its node lost) raises
there and the sweep ends with no table, and a rerun submits the finished jobs again. This
subclass, in the driver:

- submits only the jobs whose run dir does not already hold results for their config (what a
  job would skip itself, ``dabi_exp.run.run_state.plan_run``), so a rerun of the sweep command
  submits only what is missing;
- waits for every job, through requeues (a preempted or timed-out job exits without a result and
  Slurm runs it again, see :mod:`dabi_exp.run.job_process`), reading states with ``squeue``
  (no accounting database needed);
- turns a job that ended without a result into a failed job whose message names its Slurm job id,
  state and log, writes that into the job's dir for the table, and re-makes the sweep's table
  once every job has ended (the jobs' own table updates ran on their nodes).
"""

from __future__ import annotations

import copy
import logging
import subprocess
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from hydra.core.hydra_config import HydraConfig
from hydra.core.singleton import Singleton
from hydra.core.utils import JobReturn, JobStatus, filter_overrides
from hydra_plugins.hydra_submitit_launcher import submitit_launcher
from hydra_plugins.hydra_submitit_launcher.config import BaseQueueConf
from omegaconf import OmegaConf, open_dict, read_write

log = logging.getLogger(__name__)

# Slurm job states after which a job runs no more (without a requeue). PREEMPTED is left out: a
# preempted job that the partition requeues passes through it.
FINAL_STATES = {"BOOT_FAIL", "CANCELLED", "COMPLETED", "DEADLINE", "FAILED", "NODE_FAIL",
                "OUT_OF_MEMORY", "REVOKED", "SPECIAL_EXIT", "TIMEOUT"}
POLL_S = 15.0  # squeue calls, per sweep (not per job)
RESULT_GRACE_S = 30.0  # a finished job's result file may reach a network file system late


def job_dir(sweep_config) -> Path:
    """The run dir Hydra's ``run_job`` gives the job of ``sweep_config`` (``HydraConfig`` set)."""
    return Path(str(sweep_config.hydra.sweep.dir)) / str(sweep_config.hydra.sweep.subdir)


def slurm_states(job_ids: Sequence[str]) -> dict[str, str]:
    """``{job id: "STATE reason"}`` of the jobs slurmctld still knows (array tasks as ``ID_TASK``;
    the reason a pending job waits, ``None`` when none); a job missing from the answer has left
    slurmctld's memory (finished more than ``MinJobAge`` ago). Raises ``OSError`` or
    ``SubprocessError`` when squeue does not answer."""
    out = subprocess.run(["squeue", "--noheader", "--array", "--states=all", "--format=%i|%T|%r",
                          "--jobs=" + ",".join(job_ids)], check=False, capture_output=True, text=True,
                         timeout=120)
    if out.returncode != 0 and "Invalid job id" not in out.stderr:
        raise subprocess.SubprocessError(f"squeue failed ({out.returncode}): {out.stderr.strip()}")
    states = {}
    for line in out.stdout.splitlines():
        job_id, _, rest = line.strip().partition("|")
        state, _, reason = rest.partition("|")
        if job_id:
            states[job_id] = f"{state.strip().upper()} {reason.strip() or 'None'}"
    return states


# Why a pending job waits that is no sign of trouble (a free node or its turn comes by itself)
ORDINARY_WAITS = {"None", "Priority", "Resources", "JobArrayTaskLimit", "BeginTime", "Dependency"}
STUCK_LOG_S = 600.0  # how often the driver says which jobs wait on something that needs a person


class SlurmLauncher(submitit_launcher.SlurmLauncher):
    def _sweep_config(self, overrides: Sequence[str], idx: int):
        sweep_config = self.hydra_context.config_loader.load_sweep_config(self.config, list(overrides))
        with open_dict(sweep_config.hydra.job):
            sweep_config.hydra.job.num = idx
        return sweep_config

    def _finished(self, overrides: Sequence[str], idx: int) -> Path | None:
        """The job's run dir when it already holds results for this config, else None."""
        from dabi_exp.run.run_state import SKIP, plan_run

        sweep_config = self._sweep_config(overrides, idx)
        before = HydraConfig.instance().cfg
        HydraConfig.instance().set_config(sweep_config)  # ${hydra:...} (method, cache_dir) resolve
        try:
            run_dir = job_dir(sweep_config)
            task_cfg = copy.deepcopy(sweep_config)
            with read_write(task_cfg), open_dict(task_cfg):
                del task_cfg["hydra"]
            return run_dir if plan_run(task_cfg, run_dir) == SKIP else None
        except ValueError:  # another experiment in that dir: the job itself says so
            return None
        finally:
            HydraConfig.instance().cfg = before

    def launch(self, job_overrides: Sequence[Sequence[str]], initial_job_idx: int) -> Sequence[JobReturn]:
        assert self.config is not None and self.hydra_context is not None
        sweep_dir = Path(str(self.config.hydra.sweep.dir))
        sweep_dir.mkdir(parents=True, exist_ok=True)
        returns: dict[int, JobReturn] = {}
        to_submit = []
        for idx, overrides in enumerate(job_overrides, start=initial_job_idx):
            done = self._finished(overrides, idx)
            if done is not None:
                log.info("\t#%d : %s: finished already in %s, not submitted", idx,
                         " ".join(filter_overrides(overrides)), done)
                returns[idx] = JobReturn(overrides=list(overrides), status=JobStatus.COMPLETED,
                                         working_dir=str(done))
                continue
            log.info("\t#%d : %s", idx, " ".join(filter_overrides(overrides)))
            to_submit.append((list(overrides), "hydra.sweep.dir", idx, f"job_id_for_{idx}",
                              Singleton.get_state()))
        if to_submit:
            executor = self._executor()
            log.info("Submitit 'slurm' sweep output dir : %s", sweep_dir)
            jobs = executor.map_array(self, *zip(*to_submit))
            log.info("Submitted %d Slurm job(s): %s", len(jobs), ", ".join(j.job_id for j in jobs))
            for (overrides, _, idx, _, _), job, ret in zip(to_submit, jobs, wait_for_jobs(jobs)):
                if ret is None:  # ended without a result: name it where the table looks
                    ret = self._failed(overrides, idx, job)
                returns[idx] = ret
            from dabi_exp.report.callback import write_sweep_tables

            write_sweep_tables(sweep_dir)  # the whole sweep, once every job has ended
        return [returns[i] for i in sorted(returns)]

    def _executor(self):
        """The plugin's executor, built from the launcher's parameters as the plugin builds it."""
        import submitit

        params = dict(self.params)
        executor = submitit.AutoExecutor(cluster="slurm", folder=params.pop("submitit_folder"),
                                         slurm_max_num_timeout=params.pop("max_num_timeout"))
        base = set(OmegaConf.structured(BaseQueueConf).keys())
        executor.update_parameters(**{k if k in base else f"slurm_{k}": v for k, v in params.items()})
        return executor

    def _failed(self, overrides: list[str], idx: int, job) -> JobReturn:
        from dabi_exp.report.discovery import JOB_ERROR_NAME

        state = getattr(job, "_final_state", "unknown")
        error = getattr(job, "_error", "")
        how = (f"failed: {error}" if error else
               f"ended as {state} without a result (cancelled, killed or its node lost)")
        msg = (f"Slurm job {job.job_id} {how}; its log: {job.paths.stderr}. Rerun the sweep with the same "
               f"hydra.sweep.dir to finish it (it resumes from its checkpoint)")
        log.error("%s", msg)
        sweep_config = self._sweep_config(overrides, idx)
        before = HydraConfig.instance().cfg
        HydraConfig.instance().set_config(sweep_config)
        try:
            run_dir = job_dir(sweep_config)
        finally:
            HydraConfig.instance().cfg = before
        if run_dir.is_dir():  # a job that never started has no dir: the table names it missing
            (run_dir / JOB_ERROR_NAME).write_text(msg + "\n", encoding="utf-8")
        ret = JobReturn(overrides=overrides, status=JobStatus.FAILED, working_dir=str(run_dir))
        ret.return_value = RuntimeError(msg)
        return ret


def wait_for_jobs(jobs: Sequence[Any], poll_s: float = POLL_S,
                  grace_s: float = RESULT_GRACE_S) -> list[JobReturn | None]:
    """Each job's ``JobReturn`` once it has one, or None for a job Slurm ended without a result.
    A requeued job is waited for: its state goes back to PENDING and it runs again."""
    import submitit

    results: dict[str, JobReturn | None] = {}
    ended_at: dict[str, float] = {}
    last_poll = 0.0
    last_stuck_log = time.monotonic() - STUCK_LOG_S / 2  # the first word after 5 minutes
    seen: dict[str, str] = {}  # each job's last state, to say when one is requeued
    while len(results) < len(jobs):
        now = time.monotonic()
        poll = now - last_poll >= poll_s
        states = {}
        if poll:
            last_poll = now
            try:
                states = slurm_states([j.job_id for j in jobs if j.job_id not in results])
            except (OSError, subprocess.SubprocessError) as e:
                log.warning("%s; trying again in %.0f s", e, poll_s)
                poll = False
        for job in jobs:
            if job.job_id in results:
                continue
            if job.paths.result_pickle.exists():
                try:
                    results[job.job_id] = job.results()[0]
                    log.info("Slurm job %s has ended (%d of %d)", job.job_id, len(results), len(jobs))
                except (submitit.core.utils.UncompletedJobError, submitit.core.utils.FailedJobError) as e:
                    log.error("Slurm job %s: %s", job.job_id, e)
                    job._final_state = "FAILED"
                    lines = [ln.strip() for ln in str(e).splitlines() if ln.strip()]
                    job._error = lines[-1][:300] if lines else type(e).__name__  # the exception's line
                    results[job.job_id] = None
                continue
            if not poll:
                continue
            state = states.get(job.job_id, "GONE").split()[0]
            if state in FINAL_STATES or state == "GONE":
                first = ended_at.setdefault(job.job_id, now)
                if now - first >= grace_s:
                    job._final_state = state
                    results[job.job_id] = None
                    log.warning("Slurm job %s ended as %s without a result (%d of %d)", job.job_id, state,
                                len(results), len(jobs))
            else:
                ended_at.pop(job.job_id, None)  # requeued: it runs again
                if state == "PENDING" and seen.get(job.job_id) not in (None, "PENDING"):
                    log.warning("Slurm job %s was requeued (%s -> PENDING); waiting for it to run again",
                                job.job_id, seen[job.job_id])
            seen[job.job_id] = state
        stuck = {i: s.split(None, 1)[1] for i, s in states.items() if i not in results
                 and s.startswith("PENDING ") and s.split(None, 1)[1] not in ORDINARY_WAITS}
        if stuck and now - last_stuck_log >= STUCK_LOG_S:
            last_stuck_log = now
            log.warning("Waiting for Slurm job(s) that cannot start now: %s. A drained or down node: "
                        "`scontrol update nodename=NODE state=resume`; or `scancel` them, and this "
                        "sweep names them in its table, and a rerun of the same command finishes them",
                        ", ".join(f"{i} ({r})" for i, r in sorted(stuck.items())))
        if len(results) < len(jobs):
            time.sleep(1.0)
    return [results[j.job_id] for j in jobs]
