"""Keep the evidence of a sweep without its bulk: copy every job's small records (each
``results.json``, ``training.json``, the resolved config, the Hydra overrides and a failed job's error) into an archive
dir, one sub-dir per job, so ``python -m dabi_exp.table`` re-makes the tables from the archive alone.
Checkpoints, frames, videos and logs stay behind.

Each job is published atomically (a temp dir, then a rename): an interrupted archive leaves either
the old copy of a job or the new one, never half of it.

:func:`restore_jobs` goes the other way: it puts the archived records of finished jobs back into a
sweep dir that lacks them (a fresh clone has no ``outputs/``), so a rerun of the sweep skips those
jobs (:mod:`dabi_exp.run.run_state`) instead of training them again.
"""

from __future__ import annotations

import shutil
from dataclasses import dataclass
from pathlib import Path

from dabi_exp.util.atomic_io import atomic_directory, atomic_write_bytes
from dabi_exp.report.discovery import JOB_ERROR_NAME, find_job_dirs, is_run_dir
from dabi_exp.formats.results import RESULTS_RELPATH

# What a job dir keeps in the archive (relative paths; globs allowed). Everything the table app
# reads, and what says how the run was made.
KEPT = (RESULTS_RELPATH.as_posix(), "eval/step_*/results.json", "training.json", "config_resolved.yaml",
        ".hydra/overrides.yaml", JOB_ERROR_NAME, "probe.json")


@dataclass
class ArchivedJob:
    source: Path
    dest: Path
    files: int
    has_results: bool


def job_dirs(source: Path) -> list[Path]:
    """The job dirs of a sweep dir, or ``[source]`` for a run dir (as the table app reads them)."""
    source = Path(source)
    if is_run_dir(source):
        return [source]
    return find_job_dirs(source)


def kept_files(job: Path) -> list[Path]:
    """The files of ``job`` that the archive keeps (:data:`KEPT`), sorted."""
    return sorted({f for pattern in KEPT for f in job.glob(pattern) if f.is_file()})


def archive_jobs(source: Path, dest: Path) -> list[ArchivedJob]:
    """Copy the kept files of every job under ``source`` into ``dest/<job name>/`` (a sweep dir)
    or into ``dest`` itself (a run dir), replacing an earlier copy of the same job. Jobs without any kept file
    are skipped (never started); a job that failed keeps its config, so the table names it."""
    source, dest = Path(source), Path(dest)
    if not source.is_dir():
        raise FileNotFoundError(f"{source}: no such sweep or run directory")
    out: list[ArchivedJob] = []
    sweep_file = source / "multirun.yaml"  # lets the table name jobs that never started
    if sweep_file.is_file():
        dest.mkdir(parents=True, exist_ok=True)
        atomic_write_bytes(dest / "multirun.yaml", sweep_file.read_bytes())
    for job in job_dirs(source):
        files = kept_files(job)
        if not files:
            continue
        target = dest / job.relative_to(source) if job != source else dest
        with atomic_directory(target, replace=True) as tmp:
            for f in files:
                rel = f.relative_to(job)
                (tmp / rel).parent.mkdir(parents=True, exist_ok=True)
                shutil.copy2(f, tmp / rel)
        out.append(ArchivedJob(job, target, len(files), job / RESULTS_RELPATH in files))
    return out


def restore_jobs(archive: Path, sweep_dir: Path) -> list[Path]:
    """Copy every finished job of the archive dir ``archive`` (one with ``eval/results.json``) into
    ``sweep_dir/<job name>/`` where that job has no results yet; returns the restored job dirs.
    Failed jobs are not restored (the sweep reruns them), and a job that finished in the sweep dir
    is left alone. The results file is written last, each file atomically, so an interrupted
    restore leaves a job that the sweep trains again rather than one it skips half-recorded."""
    archive, sweep_dir = Path(archive), Path(sweep_dir)
    if not archive.is_dir():
        raise FileNotFoundError(f"{archive}: no such archive directory")
    restored: list[Path] = []
    for job in find_job_dirs(archive):
        if not (job / RESULTS_RELPATH).is_file():
            continue
        target = sweep_dir / job.relative_to(archive)
        if (target / RESULTS_RELPATH).is_file():
            continue
        files = sorted(kept_files(job), key=lambda f: f == job / RESULTS_RELPATH)  # the final results last
        for f in files:
            atomic_write_bytes(target / f.relative_to(job), f.read_bytes())
        restored.append(target)
    return restored
