"""Run one sweep job in its own process, so that a job the OOM killer takes down fails alone.

joblib's loky pool treats a worker killed by a signal as a broken pool: it raises
``TerminatedWorkerError`` in every healthy job too and the sweep ends without a table. Each
multirun job therefore runs the pipeline in a child process (a plain ``subprocess``: launcher
workers may be daemonic, and a fresh interpreter is fork-safe with OpenMP). The launcher's worker
only waits: a child that dies by a signal becomes an ordinary failed job with a message in the
job's own log, the other jobs go on, and the table callback still writes the sweep's tables. A
child's own exception is logged, with its traceback, in the job's log file as well.

    python -m dabi_exp.run.job_process CONFIG.yaml RUN_DIR PARALLEL_JOBS LOG_FILE ERROR_FILE
"""

from __future__ import annotations

import logging
import os
import signal
import subprocess
import sys
from pathlib import Path

from omegaconf import DictConfig, OmegaConf

from dabi_exp.formats.recording import RecordingError
from dabi_exp.report.discovery import JOB_ERROR_NAME
from dabi_exp.run import slurm_job
from dabi_exp.run.pipeline import run_pipeline
from dabi_exp.util import preemption
from dabi_exp.util.preemption import REQUEUE_EXIT, SIGNALS

log = logging.getLogger(__name__)

LOG_FORMAT = "[%(asctime)s][%(name)s][%(levelname)s] - %(message)s"  # Hydra's job-log format


class JobFailed(RuntimeError):
    """The job's process failed or was killed; the message says how and where its log is."""


class JobPreempted(JobFailed):
    """The job's process got a preemption signal, checkpointed and exited for requeue."""


def _submitit_requeue_signal() -> int | None:
    """The signal submitit's own handler requeues the job on, when this is a submitit job."""
    if "SUBMITIT_EXECUTOR" not in os.environ and "SUBMITIT_FOLDER" not in os.environ:
        return None
    try:
        import submitit

        return int(submitit.JobEnvironment._usr_sig())
    except Exception:  # noqa: BLE001 - not inside a submitit job after all
        return None


def run_job_process(cfg: DictConfig, run_dir: str | Path, parallel_jobs: int | None,
                    log_file: str | Path | None) -> None:
    """Run :func:`dabi_exp.run.pipeline.run_pipeline` for ``cfg`` in a child process and wait."""
    run_dir = Path(run_dir)
    run_dir.mkdir(parents=True, exist_ok=True)
    cfg_file = run_dir / ".job_config.yaml"
    err_file = run_dir / JOB_ERROR_NAME
    err_file.unlink(missing_ok=True)
    # resolved here: ${hydra:...} interpolations need this process's HydraConfig
    cfg_file.write_text(OmegaConf.to_yaml(cfg, resolve=True), encoding="utf-8")
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(p for p in sys.path if p)}
    cmd = [sys.executable, "-m", "dabi_exp.run.job_process", str(cfg_file), str(run_dir),
           str(parallel_jobs or 0), str(log_file or ""), str(err_file)]
    proc = subprocess.Popen(cmd, env=env)
    # A preemption signal to this (launcher) process goes to the job process, which checkpoints and
    # exits with REQUEUE_EXIT; only then does the launcher's own handler (submitit's requeue) run.
    received: list[tuple[int, object]] = []
    previous = {}

    def forward(signum, frame):
        received.append((signum, frame))
        if proc.poll() is None:
            proc.send_signal(signum)

    for sig in SIGNALS:
        try:
            previous[sig] = signal.signal(sig, forward)
        except ValueError:  # not the main thread (a threaded launcher): the job gets signals directly
            break
    try:
        code = proc.wait()
    except BaseException:  # the launcher is being stopped: take the job down with it
        proc.kill()
        proc.wait()
        raise
    finally:
        for sig, handler in previous.items():
            signal.signal(sig, handler)
    where = f"; its log: {log_file}" if log_file else ""
    if code == REQUEUE_EXIT:
        detail = err_file.read_text(encoding="utf-8").strip() if err_file.is_file() else "preempted"
        log.warning("%s", detail)
        # let the launcher requeue it: the handler the signal had here (submitit's), or submitit's
        # requeue signal when the job process alone was signalled
        for signum, frame in received[:1]:
            handler = previous.get(signum)
            if callable(handler):
                handler(signum, frame)
        requeue = _submitit_requeue_signal()
        if requeue is not None and not received:
            os.kill(os.getpid(), requeue)
        if slurm_job.requeued_by_slurm():
            # Slurm requeued it (scontrol requeue, a requeueing preemption, a lost node) and runs
            # it again: exit with no result, so that submitit's driver waits for the requeued job
            # instead of taking this run's exit as the job's end (a SystemExit, not an Exception:
            # neither Hydra's run_job nor submitit records it as a result)
            log.warning("Slurm job %s was requeued; the requeued job resumes from the checkpoint",
                        slurm_job.shown_job_id())
            raise SystemExit(REQUEUE_EXIT)
        if slurm_job.slurm_job_id() is not None:
            # a SIGTERM that Slurm follows with no requeue: scancel, or a preemption that cancels
            detail = (f"Slurm job {slurm_job.shown_job_id()} was stopped and not requeued (scancel, or a "
                      f"preemption that cancels); {detail}")
            err_file.write_text(detail + "\n", encoding="utf-8")  # the table names it
        raise JobPreempted(detail + where)
    if code < 0:
        name = signal.Signals(-code).name if -code in signal.Signals._value2member_map_ else str(-code)
        msg = (f"job process {proc.pid} was killed by {name}"
               f"{' (out of memory?)' if name == 'SIGKILL' else ''}; rerun the sweep with the same "
               f"hydra.sweep.dir to resume it from its checkpoint")
        log.error("%s", msg)
        err_file.write_text(msg + "\n", encoding="utf-8")  # the table names it
        raise JobFailed(msg + where)
    if code != 0:
        detail = err_file.read_text(encoding="utf-8").strip() if err_file.is_file() else f"exit code {code}"
        raise JobFailed(detail + where)
    cfg_file.unlink(missing_ok=True)


def _child(cfg_file: str, run_dir: str, parallel_jobs: str, log_file: str, err_file: str) -> int:
    root = logging.getLogger()
    root.setLevel(logging.INFO)
    fmt = logging.Formatter(LOG_FORMAT)
    handlers: list[logging.Handler] = [logging.StreamHandler(sys.stdout)]
    if log_file:
        handlers.append(logging.FileHandler(log_file, mode="a", encoding="utf-8"))
    for h in handlers:
        h.setFormatter(fmt)
        root.addHandler(h)
    preemption.install()  # SIGTERM/SIGUSR1/SIGUSR2: checkpoint, then exit with REQUEUE_EXIT

    def fail(msg: str) -> None:
        Path(err_file).write_text(msg + "\n", encoding="utf-8")

    try:
        cfg = OmegaConf.load(cfg_file)
        run_pipeline(cfg, run_dir, parallel_jobs=int(parallel_jobs) or None)
    except preemption.Preempted as e:
        log.warning("%s", e)
        fail(str(e))
        return preemption.REQUEUE_EXIT
    except (RecordingError, ValueError) as e:  # a config or data error: the message says it all
        log.error("%s", e)
        fail(f"{type(e).__name__}: {e}")
        return 2
    except BaseException as e:  # noqa: BLE001 - a bug: the traceback goes into the job's log
        log.exception("job failed")
        fail(f"{type(e).__name__}: {e}")
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(_child(*sys.argv[1:6]))
