"""Table II numbers from the runs that :mod:`dabi_exp.report.discovery` found.

Jobs that produced no valid results are named in :attr:`Collection.problems` and the rest is still
tabled.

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

from dabi_exp.formats.results import STAGES, result_stages
from dabi_exp.report.checkpoints import CurvePoint, load_curve_points
from dabi_exp.report.discovery import Run, find_runs, shown_path
from dabi_exp.report.seeds import SeedStatistics, seed_statistics
from dabi_exp.tasks.seam import LEGACY_TASK, Task, load_paper_table, packaged_task

GROUPS: tuple[str, ...] = ("trained", "untrained", "all")
Z_95 = 1.959963984540054  # two-sided 95% normal quantile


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
    label: str = ""  # as printed (the results' label, else the name)
    last_stage: str = "close"  # the task's full-task stage
    paper_values: dict[str, float] | None = None  # the task's paper table row, if any

    @property
    def total(self) -> float:
        return self.pct[self.last_stage]

    def paper(self) -> dict[str, float] | None:
        return self.paper_values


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
    # the task every tabled run belongs to (from results.json; Put-in-Drawer's when unnamed)
    task: str = "put_in_drawer"
    task_title: str = "Put-in-Drawer"
    stages: tuple[str, ...] = STAGES
    paper_table: dict | None = None
    object_order: list[str] = field(default_factory=list)  # objects in the order results list them

    def objects(self, method: str, group: str = "all") -> list[str]:
        """Objects evaluated for ``method`` in table order: trained first, then untrained."""
        cells = [c for (m, _), c in self.cells.items() if m == method]
        order = {name: i for i, name in enumerate(self.object_order)}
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


def collect(dirs: Iterable, relative_to: Path | None = None) -> Collection:
    """Aggregate run dirs, sweep dirs (or results.json files) into a :class:`Collection`.

    ``relative_to``: the folder the tables will be written to; the problem lines then name paths
    relative to it, so a table re-made from another working dir, or from the dirs spelled
    absolute instead of relative, has the same lines.

    Never raises for bad or missing input: a missing dir, a job without results, an invalid
    results.json, or a job listed in multirun.yaml without a job dir becomes a line in
    ``problems`` (which dir, why) and everything else is still tabled.
    """
    col = build_collection(*find_runs(dirs, relative_to), relative_to=relative_to)
    col.checkpoints, checkpoint_problems = load_curve_points(col.runs, relative_to)
    col.problems += checkpoint_problems
    return col


# --------------------------------------------------------------------------- numbers


def errored_trials_note(run: Run, relative_to: Path | None = None) -> str | None:
    """A line naming the trials of ``run`` that a sim exception ended (they are tabled as failed
    at the stage reached, so the reader must know how many there were)."""
    errors = [t["error"] for e in run.data["objects"] for t in e["trials"] if t.get("error")]
    n = max(len(errors), int(run.data.get("errored_trials") or 0))
    if not n:
        return None
    total = sum(len(e["trials"]) for e in run.data["objects"])
    first = f"; first: {errors[0]}" if errors else ""
    return (f"{shown_path(run.job_dir, relative_to)} (method {run.method!r} seed {run.seed}): "
            f"{n} of {total} trials ended by an exception in a sim step, tabled as failed at the "
            f"stage reached{first}")


def _pct(k: int, n: int) -> float:
    return 100.0 * k / n


def _legacy_task() -> tuple[str, str, tuple[str, ...], str | None]:
    task = packaged_task(LEGACY_TASK)
    return LEGACY_TASK, task.title or LEGACY_TASK, STAGES, task.paper_table


def _task_of(run: Run) -> tuple[str, str, tuple[str, ...], str | None]:
    """(task, title, stages, paper table path) a results file names; the legacy task's
    (Put-in-Drawer) when it names none (files written before tasks were configurable)."""
    data = run.data
    if "stages" not in data:
        return _legacy_task()
    name = str(data.get("task", "task"))
    return name, str(data.get("task_title") or name), result_stages(data), data.get("paper_table")


def _label(obj: str, entry: dict, task: Task | None) -> str:
    if isinstance(entry.get("label"), str):
        return entry["label"]
    return task.objects[obj].label if task is not None and obj in task.objects else obj


def build_collection(runs: list[Run], problems: list[str] | None = None,
                     relative_to: Path | None = None) -> Collection:
    """Compute every number of the tables from valid runs (all of one task: runs of another
    task than the first run's are named in the problems and left out)."""
    problems = list(problems or [])
    task = _task_of(runs[0]) if runs else _legacy_task()
    name, title, stages, paper_path = task
    packaged = packaged_task(name)  # a task we ship: its table order, labels and trained flags
    kept = []
    for run in runs:
        other = _task_of(run)
        if other[0] != name or other[2] != stages:
            problems.append(f"{shown_path(run.job_dir, relative_to)}: task {other[0]!r} "
                            f"(stages {list(other[2])}) differs from the first run's task {name!r} "
                            f"(stages {list(stages)}); not tabled")
        else:
            kept.append(run)
    runs = kept
    last = stages[-1]
    paper: dict | None = None
    try:
        paper = load_paper_table(paper_path)
    except ValueError as e:
        problems.append(f"task {name!r}: {e}; tabled without paper numbers")
    first_seen: list[str] = []
    object_order: list[str] = []
    for run in runs:
        if run.method not in first_seen:
            first_seen.append(run.method)
        for entry in run.data["objects"]:
            if entry["object"] not in object_order:
                object_order.append(entry["object"])
    if name == LEGACY_TASK and packaged is not None:  # Table I's order, whatever order the files list them in
        catalogue = packaged.object_names
        object_order.sort(key=lambda o: catalogue.index(o) if o in catalogue else len(catalogue))
    paper_methods = list(paper or {})
    methods = [m for m in paper_methods if m in first_seen] + [
        m for m in first_seen if m not in paper_methods
    ]
    paper_columns = (*stages, "total")

    def paper_row(method: str, obj: str) -> dict[str, float] | None:
        row = (paper or {}).get(method, {}).get(obj)
        return None if row is None else {c: row[c] for c in paper_columns if c in row}

    seen_pairs: dict[tuple[str, int], Path] = {}
    for run in runs:
        key = (run.method, run.seed)
        if key in seen_pairs:
            problems.append(
                f"{shown_path(run.job_dir, relative_to)}: method {run.method!r} seed {run.seed} "
                f"also in {shown_path(seen_pairs[key], relative_to)}; both are tabled as separate "
                "replicates (the seed statistics pool their trials into that one seed)"
            )
        else:
            seen_pairs[key] = run.job_dir

    for run in runs:
        note = errored_trials_note(run, relative_to)
        if note:
            problems.append(note)
    col = Collection(runs=list(runs), problems=problems, methods=methods, task=name, task_title=title,
                     stages=stages, paper_table=paper, object_order=object_order)
    for method in methods:
        mruns = [r for r in runs if r.method == method]
        for obj in object_order:
            entries = [(r, r.object_entry(obj)) for r in mruns]
            entries = [(r, e) for r, e in entries if e is not None]
            if not entries:
                continue
            flags = {e["trained"] for _, e in entries}
            trained = entries[0][1]["trained"]
            if len(flags) > 1:
                known = packaged is not None and obj in packaged.objects
                trained = packaged.objects[obj].trained if known else trained
                problems.append(
                    f"method {method!r} object {obj!r}: runs disagree on 'trained'; "
                    f"using {trained} ({f'conf/task/{name}.yaml' if known else 'the first run'})"
                )
            counts = {s: 0 for s in stages}
            n = 0
            seeds, per_seed = [], []
            for r, e in entries:
                rc = {s: sum(bool(t["stages"][s]) for t in e["trials"]) for s in stages}
                rn = len(e["trials"])
                for s in stages:
                    counts[s] += rc[s]
                n += rn
                seeds.append(r.seed)
                per_seed.append({s: _pct(rc[s], rn) for s in stages})
            col.cells[(method, obj)] = Cell(
                method=method,
                object=obj,
                trained=trained,
                trials=n,
                successes=counts,
                pct={s: _pct(counts[s], n) for s in stages},
                seeds=seeds,
                per_seed=per_seed,
                mean={s: _mean([p[s] for p in per_seed]) for s in stages},
                std={s: _std([p[s] for p in per_seed]) for s in stages},
                label=_label(obj, entries[0][1], packaged),
                last_stage=last,
                paper_values=paper_row(method, obj),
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
                         for s in stages}
                    )
                run_means.append({s: _mean([v[s] for v in vals]) for s in stages})
            rows = [paper_row(method, o) for o in objs]
            group_paper = None
            if rows and all(r is not None for r in rows):
                group_paper = {c: _mean([r[c] for r in rows]) for c in paper_columns}
            col.groups[(method, group)] = GroupMean(
                method=method,
                group=group,
                objects=objs,
                trials=sum(c.trials for c in cells),
                pct={s: _mean([c.pct[s] for c in cells]) for s in stages},
                per_seed=run_means,
                mean={s: _mean([m[s] for m in run_means]) for s in stages},
                std={s: _std([m[s] for m in run_means]) for s in stages},
                paper=group_paper,
            )

        cells = [col.cells[(method, o)] for o in col.objects(method)]
        trials = sum(c.trials for c in cells)
        succ = sum(c.successes[last] for c in cells)
        lo, hi = wilson_interval(succ, trials)
        paper_total = None
        if cells and all(c.paper_values is not None for c in cells):
            paper_total = _mean([c.paper_values["total"] for c in cells])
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
    results_by_method = {m: [r.data for r in runs if r.method == m] for m in methods}
    # a floor is a method whose results name the baseline they are (blind replay does)
    floors = [m for m, results in results_by_method.items() if any(d.get("baseline") for d in results)]
    col.statistics = seed_statistics(results_by_method, floors=floors)
    return col
