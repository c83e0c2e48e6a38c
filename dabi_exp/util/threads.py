"""How many torch threads one job may use: the machine's cores shared by parallel sweep jobs.

``threads=auto`` never asks for more threads than the job's share of the cores: with as many
parallel jobs as cores (or more), every job gets exactly one. Spin-waiting OpenMP threads collapse
when they outnumber free cores (measured: 2 threads on a busy 2-core machine trained 20x slower
than 1), so oversubscription is never worth it. The count is a pure function of the core count and
the launcher's ``n_jobs``, never of the machine's momentary load, so a run is reproducible at its
thread count (thread counts change float rounding of parallel reductions).
"""

from __future__ import annotations

import os


def machine_cores() -> int:
    """Cores this process may run on: its CPU affinity (e.g. under taskset or a cgroup), and inside
    a Slurm job no more than the CPUs it was given (``SLURM_CPUS_PER_TASK``: a cluster without
    CPU binding, ``TaskPlugin=task/none``, leaves the affinity at the whole node)."""
    if hasattr(os, "sched_getaffinity"):
        cores = max(1, len(os.sched_getaffinity(0)))
    else:
        cores = os.cpu_count() or 1
    slurm_cpus = os.environ.get("SLURM_CPUS_PER_TASK", "")
    if slurm_cpus.isdigit() and int(slurm_cpus) > 0:
        cores = min(cores, int(slurm_cpus))
    return cores


def job_threads(requested, parallel_jobs: int | None, cores: int | None = None) -> int:
    """``requested`` threads, or with ``auto`` the cores divided among ``parallel_jobs`` jobs
    (one thread each when jobs >= cores)."""
    from dabi_exp.util.config_values import check_threads

    if check_threads(requested) not in (None, "auto"):
        return int(requested)
    cores = machine_cores() if cores is None else int(cores)
    jobs = parallel_jobs if parallel_jobs and parallel_jobs > 0 else 1
    if jobs >= cores:
        return 1
    return max(1, cores // jobs)


def joblib_jobs(n_jobs: int, cores: int | None = None) -> int:
    """joblib's meaning of ``n_jobs``: -1 all cores, -2 all but one, ... (never below 1)."""
    cores = machine_cores() if cores is None else int(cores)
    n = int(n_jobs)
    return max(1, cores + 1 + n) if n < 0 else max(1, n)


def launcher_jobs() -> int | None:
    """Parallel jobs of the running Hydra launcher (joblib's n_jobs), None outside a multirun."""
    try:
        from hydra.core.hydra_config import HydraConfig

        hc = HydraConfig.get()
    except Exception:
        return None
    if hc.mode.name != "MULTIRUN":
        return None
    n = hc.launcher.get("n_jobs")
    if n is None:
        return None
    return joblib_jobs(int(n))
