"""Aggregate run / sweep directories into Table II numbers.

A *run dir* holds ``eval/results.json`` (and ``.hydra/``, ``config_resolved.yaml``, ...). A *sweep
dir* (``hydra.sweep.dir``) holds ``multirun.yaml`` and one job dir per job. Jobs that produced no
valid results are named in :attr:`Collection.problems` and the rest is still tabled.

Numbers:
- per method × object, stage % *pooled* over every trial of every run (the CSV values), and per
  run ("seed") stage % giving mean ± sample std (ddof=1) across runs (the md/tex cells);
- per method, trained / untrained / all means: the mean over objects of the pooled %, and per run
  the mean over that run's objects, giving mean ± std across runs;
- per method, full-task successes (close) / trials over all objects with a 95% Wilson score
  interval: a within-seed figure (it treats every trial of every seed as independent);
- per method and pair of methods, the numbers with the seed as unit (:mod:`.seeds`):
  :attr:`Collection.statistics`; the results of further checkpoints of each run (budget curve,
  :mod:`.checkpoints`): :attr:`Collection.checkpoints`.
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import dataclass, field
from pathlib import Path

from dabi_exp.objects import ALL_OBJECTS, OBJECTS
from dabi_exp.report.checkpoints import CurvePoint, load_curve_points
from dabi_exp.report.paper import PAPER_COLUMNS, PAPER_TABLE2, paper_row
from dabi_exp.report.results import RESULTS_RELPATH, STAGES, load_results
from dabi_exp.report.seeds import SeedStatistics, seed_statistics

GROUPS: tuple[str, ...] = ("trained", "untrained", "all")
Z_95 = 1.959963984540054  # two-sided 95% normal quantile
_MAX_DEPTH = 4  # how deep below a sweep dir job dirs are looked for (nested hydra.sweep.subdir)


def wilson_interval(successes: int, trials: int, z: float = Z_95) -> tuple[float, float]:
    """Wilson score interval for a binomial proportion, as fractions in [0, 1]."""
    if trials <= 0:
        return (0.0, 1.0)
    p = successes / trials
    z2 = z * z
    denom = 1.0 + z2 / trials
    centre = (p + z2 / (2 * trials)) / denom
    half = z * math.sqrt(p * (1 - p) / trials + z2 / (4 * trials * trials)) / denom
    return (max(0.0, centre - half), min(1.0, centre + half))


def _mean(xs: list[float]) -> float:
    return sum(xs) / len(xs)


def _std(xs: list[float]) -> float | None:
    """Sample standard deviation (ddof=1); None for fewer than two values."""
    if len(xs) < 2:
        return None
    m = _mean(xs)
    return math.sqrt(sum((x - m) ** 2 for x in xs) / (len(xs) - 1))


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


@dataclass
class Cell:
    """One method × object row."""

    method: str
    object: str
    trained: bool
    trials: int
    successes: dict[str, int]  # stage -> trials reaching it
    pct: dict[str, float]  # stage -> pooled percent
    seeds: list[int]  # run seed of each replicate, same order as per_seed
    per_seed: list[dict[str, float]]  # stage -> percent, one per run
    mean: dict[str, float]  # stage -> mean over runs of per_seed
    std: dict[str, float | None]  # stage -> sample std over runs (None with one run)

    @property
    def label(self) -> str:
        return OBJECTS[self.object].label

    @property
    def total(self) -> float:
        return self.pct["close"]

    def paper(self) -> dict[str, float] | None:
        return paper_row(self.method, self.object)


@dataclass
class GroupMean:
    """Mean over a method's trained / untrained / all objects."""

    method: str
    group: str
    objects: list[str]
    trials: int
    pct: dict[str, float]  # mean over objects of the pooled percent
    per_seed: list[dict[str, float]]
    mean: dict[str, float]
    std: dict[str, float | None]
    paper: dict[str, float] | None  # paper's mean over the same objects


@dataclass
class MethodSummary:
    method: str
    seeds: list[int]
    n_runs: int
    trials: int
    successes: int  # full-task (close) successes over all objects
    total_pct: float
    ci_low_pct: float
    ci_high_pct: float
    paper_total_pct: float | None  # paper's pooled total over the same objects


@dataclass
class Collection:
    runs: list[Run] = field(default_factory=list)
    problems: list[str] = field(default_factory=list)
    methods: list[str] = field(default_factory=list)
    cells: dict[tuple[str, str], Cell] = field(default_factory=dict)
    groups: dict[tuple[str, str], GroupMean] = field(default_factory=dict)
    summaries: dict[str, MethodSummary] = field(default_factory=dict)
    statistics: SeedStatistics = field(default_factory=SeedStatistics)  # the seed as unit
    checkpoints: list[CurvePoint] = field(default_factory=list)  # every checkpoint's results

    def objects(self, method: str, group: str = "all") -> list[str]:
        """Objects evaluated for ``method`` in table order: trained first, then untrained."""
        cells = [c for (m, _), c in self.cells.items() if m == method]
        order = {name: i for i, name in enumerate(ALL_OBJECTS)}
        cells.sort(key=lambda c: (not c.trained, order[c.object]))
        if group == "trained":
            cells = [c for c in cells if c.trained]
        elif group == "untrained":
            cells = [c for c in cells if not c.trained]
        return [c.object for c in cells]

    def rows(self) -> list[Cell]:
        """Every method × object cell in table order."""
        return [self.cells[(m, o)] for m in self.methods for o in self.objects(m)]

    @property
    def empty(self) -> bool:
        return not self.runs


# --------------------------------------------------------------------------- discovery


def _is_job_dir(path: Path) -> bool:
    return (
        (path / RESULTS_RELPATH).is_file()
        or (path / ".hydra").is_dir()
        or (path / "config_resolved.yaml").is_file()
    )


def _find_job_dirs(sweep: Path) -> list[Path]:
    found: list[Path] = []

    def walk(d: Path, depth: int) -> None:
        try:
            children = sorted(p for p in d.iterdir() if p.is_dir() and not p.name.startswith("."))
        except OSError:
            return
        for child in children:
            if _is_job_dir(child):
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
    """Override lists of every job the BasicSweeper would launch, from multirun.yaml; None when
    that can't be worked out (other sweeper, unparsable overrides)."""
    cfg = _read_yaml(sweep / "multirun.yaml")
    try:
        hydra_cfg = cfg["hydra"]
        target = str((hydra_cfg.get("sweeper") or {}).get("_target_", ""))
        if not target.endswith("BasicSweeper"):
            return None
        from hydra._internal.core_plugins.basic_sweeper import BasicSweeper
        from hydra.core.override_parser.overrides_parser import OverridesParser

        params = (hydra_cfg.get("sweeper") or {}).get("params") or {}
        args = [f"{k}={v}" for k, v in params.items()]
        args += list((hydra_cfg.get("overrides") or {}).get("task") or [])
        overrides = OverridesParser.create().parse_overrides(args)
        batches = BasicSweeper.split_arguments(overrides, None)
        return [list(job) for batch in batches for job in batch]
    except Exception:  # noqa: BLE001 - no expected-job check then
        return None


def _describe(job: Path) -> str:
    overrides = _job_overrides(job)
    return f"{job} ({' '.join(overrides)})" if overrides else str(job)


JOB_ERROR_NAME = ".job_error.txt"  # the job process's failure, written by dabi_exp.job_process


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


def _load_job(job: Path, root: Path, runs: list[Run], problems: list[str], seen: set) -> None:
    path = job / RESULTS_RELPATH
    key = path.resolve()
    if key in seen:
        return
    seen.add(key)
    if not path.is_file():
        problems.append(f"{_describe(job)}: {_why_no_results(job)}")
        return
    try:
        data = load_results(path)
    except (ValueError, OSError) as e:
        problems.append(f"{_describe(job)}: invalid results: {e}")
        return
    runs.append(Run(path=path, job_dir=job, method=data["method"], seed=data["seed"], data=data))


def collect(dirs: Iterable) -> Collection:
    """Aggregate run dirs, sweep dirs (or results.json files) into a :class:`Collection`.

    Never raises for bad or missing input: a missing dir, a job without results, an invalid
    results.json, or a job listed in multirun.yaml without a job dir becomes a line in
    ``problems`` (which dir, why) and everything else is still tabled.
    """
    runs: list[Run] = []
    problems: list[str] = []
    seen: set = set()
    for d in dirs:
        d = Path(d)
        if not d.exists():
            problems.append(f"{d}: does not exist")
            continue
        if d.is_file():
            if d.name == RESULTS_RELPATH.name and d.parent.name == RESULTS_RELPATH.parent.name:
                _load_job(d.parent.parent, d.parent.parent, runs, problems, seen)
            elif d.resolve() not in seen:  # a results file somewhere else
                seen.add(d.resolve())
                try:
                    data = load_results(d)
                except (ValueError, OSError) as e:
                    problems.append(f"{d}: invalid results: {e}")
                else:
                    runs.append(Run(d, d.parent, data["method"], data["seed"], data))
            continue
        if _is_job_dir(d) and not (d / "multirun.yaml").is_file():
            _load_job(d, d, runs, problems, seen)
            continue
        jobs = _find_job_dirs(d)
        if not jobs and not (d / "multirun.yaml").is_file():
            problems.append(
                f"{d}: neither a run dir (no {RESULTS_RELPATH.as_posix()}, .hydra/ or "
                "config_resolved.yaml) nor a sweep dir (no job subdirs, no multirun.yaml)"
            )
            continue
        for job in jobs:
            _load_job(job, d, runs, problems, seen)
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
                        f"{d}: job ({' '.join(job_overrides)}) listed in multirun.yaml has no "
                        "job dir (not started, or lost)"
                    )
        elif not jobs:
            problems.append(f"{d}: sweep dir has no job dirs yet")
    col = build_collection(runs, problems)
    col.checkpoints, checkpoint_problems = load_curve_points(col.runs)
    col.problems += checkpoint_problems
    return col


# --------------------------------------------------------------------------- numbers


def errored_trials_note(run: Run) -> str | None:
    """A line naming the trials of ``run`` that a sim exception ended (they are tabled as failed
    at the stage reached, so the reader must know how many there were)."""
    errors = [t["error"] for e in run.data["objects"] for t in e["trials"] if t.get("error")]
    n = max(len(errors), int(run.data.get("errored_trials") or 0))
    if not n:
        return None
    total = sum(len(e["trials"]) for e in run.data["objects"])
    first = f"; first: {errors[0]}" if errors else ""
    return (f"{run.job_dir} (method {run.method!r} seed {run.seed}): {n} of {total} trials ended by "
            f"an exception in a sim step, tabled as failed at the stage reached{first}")


def _pct(k: int, n: int) -> float:
    return 100.0 * k / n


def build_collection(runs: list[Run], problems: list[str] | None = None) -> Collection:
    """Compute every number of the tables from valid runs."""
    problems = list(problems or [])
    first_seen: list[str] = []
    for run in runs:
        if run.method not in first_seen:
            first_seen.append(run.method)
    methods = [m for m in PAPER_TABLE2 if m in first_seen] + [
        m for m in first_seen if m not in PAPER_TABLE2
    ]

    seen_pairs: dict[tuple[str, int], Path] = {}
    for run in runs:
        key = (run.method, run.seed)
        if key in seen_pairs:
            problems.append(
                f"{run.job_dir}: method {run.method!r} seed {run.seed} also in "
                f"{seen_pairs[key]}; both are tabled as separate replicates (the seed "
                "statistics pool their trials into that one seed)"
            )
        else:
            seen_pairs[key] = run.job_dir

    for run in runs:
        note = errored_trials_note(run)
        if note:
            problems.append(note)
    col = Collection(runs=list(runs), problems=problems, methods=methods)
    for method in methods:
        mruns = [r for r in runs if r.method == method]
        for obj in ALL_OBJECTS:
            entries = [(r, r.object_entry(obj)) for r in mruns]
            entries = [(r, e) for r, e in entries if e is not None]
            if not entries:
                continue
            flags = {e["trained"] for _, e in entries}
            trained = entries[0][1]["trained"]
            if len(flags) > 1:
                trained = OBJECTS[obj].trained
                problems.append(
                    f"method {method!r} object {obj!r}: runs disagree on 'trained'; "
                    f"using {trained} from dabi_exp.objects"
                )
            counts = {s: 0 for s in STAGES}
            n = 0
            seeds, per_seed = [], []
            for r, e in entries:
                rc = {s: sum(bool(t["stages"][s]) for t in e["trials"]) for s in STAGES}
                rn = len(e["trials"])
                for s in STAGES:
                    counts[s] += rc[s]
                n += rn
                seeds.append(r.seed)
                per_seed.append({s: _pct(rc[s], rn) for s in STAGES})
            col.cells[(method, obj)] = Cell(
                method=method,
                object=obj,
                trained=trained,
                trials=n,
                successes=counts,
                pct={s: _pct(counts[s], n) for s in STAGES},
                seeds=seeds,
                per_seed=per_seed,
                mean={s: _mean([p[s] for p in per_seed]) for s in STAGES},
                std={s: _std([p[s] for p in per_seed]) for s in STAGES},
            )

        for group in GROUPS:
            objs = col.objects(method, group)
            if not objs:
                continue
            cells = [col.cells[(method, o)] for o in objs]
            run_means = []
            for r in mruns:
                mine = [o for o in objs if r.object_entry(o) is not None]
                if not mine:
                    continue
                vals = []
                for o in mine:
                    e = r.object_entry(o)
                    vals.append(
                        {s: _pct(sum(t["stages"][s] for t in e["trials"]), len(e["trials"]))
                         for s in STAGES}
                    )
                run_means.append({s: _mean([v[s] for v in vals]) for s in STAGES})
            paper = None
            if method in PAPER_TABLE2:
                paper = {c: _mean([PAPER_TABLE2[method][o][c] for o in objs]) for c in PAPER_COLUMNS}
            col.groups[(method, group)] = GroupMean(
                method=method,
                group=group,
                objects=objs,
                trials=sum(c.trials for c in cells),
                pct={s: _mean([c.pct[s] for c in cells]) for s in STAGES},
                per_seed=run_means,
                mean={s: _mean([m[s] for m in run_means]) for s in STAGES},
                std={s: _std([m[s] for m in run_means]) for s in STAGES},
                paper=paper,
            )

        cells = [col.cells[(method, o)] for o in col.objects(method)]
        trials = sum(c.trials for c in cells)
        succ = sum(c.successes["close"] for c in cells)
        lo, hi = wilson_interval(succ, trials)
        paper_total = None
        if method in PAPER_TABLE2:
            paper_total = _mean([PAPER_TABLE2[method][c.object]["total"] for c in cells])
        seeds = sorted({r.seed for r in mruns})
        col.summaries[method] = MethodSummary(
            method=method,
            seeds=seeds,
            n_runs=len(mruns),
            trials=trials,
            successes=succ,
            total_pct=_pct(succ, trials),
            ci_low_pct=100.0 * lo,
            ci_high_pct=100.0 * hi,
            paper_total_pct=paper_total,
        )
    col.statistics = seed_statistics({m: [r.data for r in runs if r.method == m] for m in methods})
    return col
