"""How many torch threads one job may use: the machine's cores shared by parallel sweep jobs."""

from __future__ import annotations

import os


def job_threads(requested, parallel_jobs: int | None) -> int:
    """``requested`` threads, or with ``auto`` the cores divided among ``parallel_jobs`` jobs."""
    from dabi_exp.config_values import check_threads

    if check_threads(requested) not in (None, "auto"):
        return int(requested)
    cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else (os.cpu_count() or 1)
    jobs = parallel_jobs if parallel_jobs and parallel_jobs > 0 else 1
    return max(1, cores // jobs)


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
    n = int(n)
    return (os.cpu_count() or 1) if n < 0 else n
