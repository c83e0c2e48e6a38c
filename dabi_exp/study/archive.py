"""Keep the evidence of a sweep without its bulk: copy every job's small records (each
``results.json``, ``training.json``, the resolved config, the Hydra overrides and a failed job's error) into an archive
dir, one sub-dir per job, so ``python -m dabi_exp.table`` re-makes the tables from the archive alone.
Checkpoints, frames, videos and logs stay behind.

Each job is published atomically (a temp dir, then a rename): an interrupted archive leaves either
the old copy of a job or the new one, never half of it.

:func:`restore_jobs` goes the other way: it puts the archived records of finished jobs back into a
sweep dir that lacks them (a fresh clone has no ``outputs/``), so a rerun of the sweep skips those
jobs (:mod:`dabi_exp.run.run_state`) instead of training them again.

A job whose results name uncommitted code (a ``-dirty`` code version, from ``git describe
--dirty`` when it started) is refused: its exact code cannot be recovered from the history, so it
is not evidence. Rerun it from a clean commit (``allow_dirty=True`` archives it anyway, for
scratch work outside a study).
"""

from __future__ import annotations

import json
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


class DirtyJobError(RuntimeError):
    """A job to archive ran uncommitted code; the message names the jobs and their versions."""


def job_code_versions(job: Path) -> list[str]:
    """The code versions a finished job's results name: the evaluation's and its training's,
    for the final results and every budget-curve step."""
    versions = []
    for f in sorted(Path(job).glob("eval/**/results.json")):
        try:
            prov = json.loads(f.read_text()).get("provenance") or {}
        except (OSError, ValueError):
            continue  # unreadable results: the table app names them, the archive just copies
        for rec in (prov, prov.get("training") or {}):
            if isinstance(rec, dict) and rec.get("code_version"):
                versions.append(str(rec["code_version"]))
    return versions


def check_clean_jobs(jobs: list[Path]) -> None:
    """Raise :class:`DirtyJobError` when any job ran from a checkout with uncommitted changes."""
    dirty = [(job, v) for job in jobs for v in sorted(set(job_code_versions(job))) if v.endswith("-dirty")]
    if dirty:
        listed = "; ".join(f"{job.name}: {v}" for job, v in dirty[:5]) + (" ..." if len(dirty) > 5 else "")
        raise DirtyJobError(
            f"{len(dirty)} job record(s) ran uncommitted code ({listed}), so their exact code cannot be "
            f"recovered; nothing was archived. Rerun them from a clean commit (a git worktree of it keeps "
            f"your edits out of the way)")


def archive_jobs(source: Path, dest: Path, allow_dirty: bool = False) -> list[ArchivedJob]:
    """Copy the kept files of every job under ``source`` into ``dest/<job name>/`` (a sweep dir)
    or into ``dest`` itself (a run dir), replacing an earlier copy of the same job. Jobs without any kept file
    are skipped (never started); a job that failed keeps its config, so the table names it. A job
    that ran uncommitted code refuses the whole archive (:class:`DirtyJobError`) unless
    ``allow_dirty``."""
    source, dest = Path(source), Path(dest)
    if not source.is_dir():
        raise FileNotFoundError(f"{source}: no such sweep or run directory")
    if not allow_dirty:
        check_clean_jobs(job_dirs(source))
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
