"""Find the results of run and sweep directories: which job dirs exist, which results.json are
valid, and why the others have none (failed, still running, evaluation disabled, never started).

A *run dir* holds ``eval/results.json`` (and ``.hydra/``, ``config_resolved.yaml``, ...). A *sweep
dir* (``hydra.sweep.dir``) holds ``multirun.yaml`` and one job dir per job. The numbers made from
the runs found are :mod:`dabi_exp.report.aggregate`'s job.
"""

from __future__ import annotations

import itertools
import os
from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path

from dabi_exp.formats.results import RESULTS_RELPATH, load_results

_MAX_DEPTH = 4  # how deep below a sweep dir job dirs are looked for (nested hydra.sweep.subdir)


@dataclass
class Run:
    """One valid results.json."""

    path: Path  # the results.json
    job_dir: Path
    method: str
    seed: int
    data: dict

    def object_entry(self, obj: str) -> dict | None:
        for entry in self.data["objects"]:
            if entry["object"] == obj:
                return entry
        return None



def is_job_dir(path: Path) -> bool:
    return (
        (path / RESULTS_RELPATH).is_file()
        or (path / ".hydra").is_dir()
        or (path / "config_resolved.yaml").is_file()
    )


def is_run_dir(path: Path) -> bool:
    """A single run's dir, not a sweep dir (a sweep dir holds ``multirun.yaml``)."""
    return is_job_dir(path) and not (path / "multirun.yaml").is_file()


def find_job_dirs(sweep: Path) -> list[Path]:
    found: list[Path] = []

    def walk(d: Path, depth: int) -> None:
        try:
            children = sorted(p for p in d.iterdir() if p.is_dir() and not p.name.startswith("."))
        except OSError:
            return
        for child in children:
            if is_job_dir(child):
                found.append(child)
            elif depth < _MAX_DEPTH:
                walk(child, depth + 1)

    walk(sweep, 1)
    return found


def _read_yaml(path: Path):
    import yaml

    try:
        with open(path, encoding="utf-8") as f:
            return yaml.safe_load(f)
    except Exception:  # noqa: BLE001 - unreadable yaml only loses a hint
        return None


def _job_overrides(job: Path) -> list[str] | None:
    data = _read_yaml(job / ".hydra" / "overrides.yaml")
    if isinstance(data, list) and all(isinstance(x, str) for x in data):
        return data
    return None


def _expected_jobs(sweep: Path) -> list[list[str]] | None:
    """Override lists of every job Hydra's basic sweeper launches for multirun.yaml (the cartesian
    product of the sweep values, a later override of a key replacing an earlier one); None when
    that can't be worked out (another sweeper, unparsable overrides, an interval sweep)."""
    cfg = _read_yaml(sweep / "multirun.yaml")
    try:
        hydra_cfg = cfg["hydra"]
        target = str((hydra_cfg.get("sweeper") or {}).get("_target_", ""))
        if not target.endswith("BasicSweeper"):
            return None
        from hydra.core.override_parser.overrides_parser import OverridesParser

        params = (hydra_cfg.get("sweeper") or {}).get("params") or {}
        args = [f"{k}={v}" for k, v in params.items()]
        args += list((hydra_cfg.get("overrides") or {}).get("task") or [])
        choices: dict[str, list[str]] = {}
        for override in OverridesParser.create().parse_overrides(args):
            key = override.get_key_element()
            if not override.is_sweep_override():
                choices[key] = [f"{key}={override.get_value_element_as_str()}"]
            elif override.is_discrete_sweep():
                choices[key] = [f"{key}={value}" for value in override.sweep_string_iterator()]
            else:  # interval(): the basic sweeper refuses it itself
                return None
        return [list(job) for job in itertools.product(*choices.values())]
    except Exception:  # noqa: BLE001 - no expected-job check then
        return None


def shown_path(path: Path, relative_to: Path | None = None) -> str:
    """How a problem line names ``path``: relative to ``relative_to`` when given (the folder the
    tables are written to, so their lines read the same whether the dirs were given absolute or
    relative, from whatever working dir), else as given."""
    if relative_to is None:
        return str(path)
    try:
        shown = os.path.relpath(Path(path).resolve(), Path(relative_to).resolve())
    except ValueError:  # another drive (Windows): no relative path exists
        return str(path)
    return str(path) if shown == os.curdir else shown  # "." would name nothing to a reader


def _describe(job: Path, relative_to: Path | None) -> str:
    overrides = _job_overrides(job)
    name = shown_path(job, relative_to)
    return f"{name} ({' '.join(overrides)})" if overrides else name


JOB_ERROR_NAME = ".job_error.txt"  # the job process's failure, written by dabi_exp.run.job_process


def _job_error(job: Path) -> str:
    try:
        text = (job / JOB_ERROR_NAME).read_text(encoding="utf-8").strip()
    except (OSError, UnicodeDecodeError):
        return ""
    return f"; the job failed: {text.splitlines()[0][:300]}" if text else ""


def _why_no_results(job: Path) -> str:
    return _why_no_results_base(job) + _job_error(job)


def _why_no_results_base(job: Path) -> str:
    for cfg_path in (job / "config_resolved.yaml", job / ".hydra" / "config.yaml"):
        cfg = _read_yaml(cfg_path)
        if isinstance(cfg, dict):
            ev = cfg.get("eval")
            if isinstance(ev, dict) and ev.get("enabled") is False:
                return f"no {RESULTS_RELPATH.as_posix()}: evaluation disabled (eval.enabled=false)"
            break
    if (job / "checkpoints" / "last.ckpt").is_file():
        return (
            f"no {RESULTS_RELPATH.as_posix()} although checkpoints/last.ckpt exists "
            "(evaluation failed or is still running)"
        )
    return (
        f"no {RESULTS_RELPATH.as_posix()} and no checkpoints/last.ckpt "
        "(job failed or is still running)"
    )


def _load_job(job: Path, runs: list[Run], problems: list[str], seen: set,
              relative_to: Path | None) -> None:
    path = job / RESULTS_RELPATH
    key = path.resolve()
    if key in seen:
        return
    seen.add(key)
    if not path.is_file():
        problems.append(f"{_describe(job, relative_to)}: {_why_no_results(job)}")
        return
    try:
        data = load_results(path, shown_path(path, relative_to))
    except (ValueError, OSError) as e:
        problems.append(f"{_describe(job, relative_to)}: invalid results: {e}")
        return
    runs.append(Run(path=path, job_dir=job, method=data["method"], seed=data["seed"], data=data))


def find_runs(dirs: Iterable, relative_to: Path | None = None) -> tuple[list[Run], list[str]]:
    """The valid results of run dirs, sweep dirs (or results.json files), and the problems found
    (naming paths relative to ``relative_to`` when given, see :func:`shown_path`).

    Never raises for bad or missing input: a missing dir, a job without results, an invalid
    results.json, or a job listed in multirun.yaml without a job dir becomes a line in
    ``problems`` (which dir, why) and everything else is still tabled.
    """
    runs: list[Run] = []
    problems: list[str] = []
    seen: set = set()
    for d in dirs:
        d = Path(d)
        name = shown_path(d, relative_to)
        if not d.exists():
            problems.append(f"{name}: does not exist")
            continue
        if d.is_file():
            if d.name == RESULTS_RELPATH.name and d.parent.name == RESULTS_RELPATH.parent.name:
                _load_job(d.parent.parent, runs, problems, seen, relative_to)
            elif d.resolve() not in seen:  # a results file somewhere else
                seen.add(d.resolve())
                try:
                    data = load_results(d, name)
                except (ValueError, OSError) as e:
                    problems.append(f"{name}: invalid results: {e}")
                else:
                    runs.append(Run(d, d.parent, data["method"], data["seed"], data))
            continue
        if is_run_dir(d):
            _load_job(d, runs, problems, seen, relative_to)
            continue
        jobs = find_job_dirs(d)
        if not jobs and not (d / "multirun.yaml").is_file():
            problems.append(
                f"{name}: neither a run dir (no {RESULTS_RELPATH.as_posix()}, .hydra/ or "
                "config_resolved.yaml) nor a sweep dir (no job subdirs, no multirun.yaml)"
            )
            continue
        for job in jobs:
            _load_job(job, runs, problems, seen, relative_to)
        expected = _expected_jobs(d)
        if expected is not None:
            present = [_job_overrides(j) for j in jobs]
            present_sets = [frozenset(p) for p in present if p is not None]
            for job_overrides in expected:
                want = frozenset(job_overrides)
                if want in present_sets:
                    present_sets.remove(want)
                else:
                    problems.append(
                        f"{name}: job ({' '.join(job_overrides)}) listed in multirun.yaml has no "
                        "job dir (not started, or lost)"
                    )
        elif not jobs:
            problems.append(f"{name}: sweep dir has no job dirs yet")
    return runs, problems


