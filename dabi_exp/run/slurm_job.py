"""What Slurm did to the job this process runs in, read from inside it (``scontrol show job``).

A preemption signal (SIGTERM) means one of two things on Slurm: the job was requeued (``scontrol
requeue``, a preemption with ``PreemptMode=REQUEUE``, its node going down), and Slurm itself
starts it again; or it was cancelled (``scancel``, a preemption that cancels), and nothing will.
Slurm counts a requeue in the job's ``Restarts`` before it signals the job, while the job's own
``SLURM_RESTART_COUNT`` still holds the count it started with: a larger ``Restarts`` is a requeue.
"""

from __future__ import annotations

import logging
import os
import re
import subprocess

log = logging.getLogger(__name__)


def slurm_job_id() -> str | None:
    """This process's Slurm job id (an array task's own id), or None outside a Slurm job."""
    return os.environ.get("SLURM_JOB_ID") or None


def shown_job_id() -> str | None:
    """The id ``squeue`` and the sweep's driver show for this job: ``ARRAY_TASK`` for an array
    task (``12_3``; ``SLURM_JOB_ID`` is then another number), else the job id."""
    array, task = os.environ.get("SLURM_ARRAY_JOB_ID"), os.environ.get("SLURM_ARRAY_TASK_ID")
    return f"{array}_{task}" if array and task else slurm_job_id()


def job_field(job_id: str, name: str) -> str | None:
    """One ``Name=value`` field of ``scontrol show job -o JOB_ID``, or None when it can't be read."""
    try:
        out = subprocess.run(["scontrol", "show", "job", "-o", job_id], capture_output=True, text=True,
                             timeout=60, check=True).stdout
    except (OSError, subprocess.SubprocessError) as e:
        log.warning("scontrol show job %s failed (%s)", job_id, e)
        return None
    match = re.search(rf"(?:^|\s){re.escape(name)}=(\S*)", out)
    return match.group(1) if match else None


def requeued_by_slurm() -> bool:
    """True when Slurm has requeued the job this process runs in since it started."""
    job_id = slurm_job_id()
    if job_id is None:
        return False
    restarts = job_field(job_id, "Restarts")
    if restarts is None or not restarts.isdigit():
        return False
    return int(restarts) > int(os.environ.get("SLURM_RESTART_COUNT") or 0)
