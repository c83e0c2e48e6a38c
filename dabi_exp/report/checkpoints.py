"""Results of one training run at several checkpoints: the points of the budget curve.

Layout of a run dir (the primary endpoint is never ambiguous)::

    eval/results.json           the PRIMARY endpoint: full-task success of the run's final or
                                designated checkpoint (the checkpoint rule). Table II,
                                summary.csv and comparisons.csv use this file only.
    eval/<name>/results.json    further checkpoints of the same run, e.g.
                                eval/step_002000/results.json; each must carry checkpoint_step.
                                Used for the budget curve only.

Top-level results.json fields read here (optional; integers >= 0):

- ``checkpoint_step``: the optimizer step whose weights were evaluated;
- ``steps``: the optimizer steps behind the evaluated weights (the protocol writes it equal to
  ``checkpoint_step``; the run's total is ``training.optimizer_steps``).

A curve point's x is ``checkpoint_step``; the primary results without it fall back to ``steps``.
Results with neither give no curve point. A checkpoint's results that repeat the primary's step
with the same numbers (a copy written for the curve) are no problem.
"""

from __future__ import annotations

import csv
import io
from dataclasses import dataclass
from pathlib import Path

from dabi_exp.report.seeds import MethodSeeds, SeedCount, format_pct, full_task_counts, method_seeds
from dabi_exp.formats.results import RESULTS_RELPATH, load_results
from dabi_exp.report.discovery import Run, shown_path

CHECKPOINT_STEP = "checkpoint_step"
OPTIMIZER_STEPS = "steps"
CHECKPOINT_RESULTS_GLOB = f"*/{RESULTS_RELPATH.name}"  # under the run's eval/ dir


@dataclass(frozen=True)
class CurvePoint:
    method: str
    seed: int
    step: int  # optimizer step of the evaluated weights
    successes: int  # full-task successes
    trials: int
    path: Path
    primary: bool  # from eval/results.json


def training_step(data: dict, key: str, where) -> int | None:
    """``data[key]`` as an int >= 0, None when absent; ValueError naming the file and field."""
    if key not in data or data[key] is None:
        return None
    value = data[key]
    if isinstance(value, bool) or not isinstance(value, int) or value < 0:
        raise ValueError(f"{where}: '{key}' must be an integer >= 0 (optimizer steps), got "
                         f"{type(value).__name__} {value!r}")
    return value


def primary_step(data: dict, where) -> int | None:
    """x of the primary results on the budget curve: checkpoint_step, else steps."""
    step = training_step(data, CHECKPOINT_STEP, where)
    return training_step(data, OPTIMIZER_STEPS, where) if step is None else step


def checkpoint_results_paths(primary: Path) -> list[Path]:
    """Further checkpoints' results beside a primary ``<run>/eval/results.json`` (none for a
    results file outside that layout)."""
    if primary.name != RESULTS_RELPATH.name or primary.parent.name != RESULTS_RELPATH.parent.name:
        return []
    return sorted(primary.parent.glob(CHECKPOINT_RESULTS_GLOB))


def _point(data: dict, step: int, path: Path, primary: bool) -> CurvePoint:
    k, n = full_task_counts(data)
    return CurvePoint(method=data["method"], seed=data["seed"], step=step, successes=k, trials=n,
                      path=path, primary=primary)


def load_curve_points(runs: list[Run],
                      relative_to: Path | None = None) -> tuple[list[CurvePoint], list[str]]:
    """Every checkpoint's full-task counts of the tabled runs, and the problems found (a
    checkpoint's results invalid, without checkpoint_step, of another method or seed, or a step
    given twice in one run with other numbers: the primary wins, else the first path); paths are
    named relative to ``relative_to`` when given (see :func:`~.discovery.shown_path`)."""

    def name(path: Path) -> str:
        return shown_path(path, relative_to)

    points: list[CurvePoint] = []
    problems: list[str] = []
    for run in runs:
        mine: dict[int, CurvePoint] = {}
        try:
            step = primary_step(run.data, name(run.path))
        except ValueError as e:
            problems.append(f"{e}; left off the budget curve")
            step = None
        if step is not None:
            mine[step] = _point(run.data, step, run.path, primary=True)
        for path in checkpoint_results_paths(run.path):
            try:
                data = load_results(path, name(path))
                step = training_step(data, CHECKPOINT_STEP, name(path))
            except (ValueError, OSError) as e:
                problems.append(f"{name(path)}: invalid checkpoint results: {e}")
                continue
            if step is None:
                problems.append(f"{name(path)}: no '{CHECKPOINT_STEP}' (needed beside the primary "
                                f"{name(run.path)}); left off the budget curve")
                continue
            if (data["method"], data["seed"]) != (run.method, run.seed):
                problems.append(
                    f"{name(path)}: method {data['method']!r} seed {data['seed']} differs from the "
                    f"run's primary {name(run.path)} (method {run.method!r} seed {run.seed}); left off"
                )
                continue
            if step in mine:
                other = mine[step]
                again = _point(data, step, path, primary=False)
                # the primary's step repeated with the same counts is a plain copy: no problem
                if not other.primary or (again.successes, again.trials) != (other.successes,
                                                                            other.trials):
                    problems.append(f"{name(path)}: checkpoint_step {step} also in {name(other.path)} with "
                                    "other numbers; using the latter")
                continue
            mine[step] = _point(data, step, path, primary=False)
        points += [mine[s] for s in sorted(mine)]
    return points, problems


def has_budget_curve(points: list[CurvePoint]) -> bool:
    """A curve needs some run (method and seed) evaluated at two or more distinct steps. Seeds
    whose single checkpoint lands on different steps (best-validation selection) make no curve:
    joining them would read the seed-to-seed spread as an effect of training longer."""
    steps: dict[tuple[str, int], set[int]] = {}
    for p in points:
        steps.setdefault((p.method, p.seed), set()).add(p.step)
    return any(len(s) > 1 for s in steps.values())


def budget_curves(points: list[CurvePoint], methods: list[str]) -> dict[str, list[tuple[int, MethodSeeds]]]:
    """Per method (in ``methods`` order, then any other), per step ascending: the seed-level
    numbers (mean over seeds, two-level bootstrap interval) of the runs evaluated at that step."""
    by: dict[str, dict[int, list[dict]]] = {}
    for p in points:
        by.setdefault(p.method, {}).setdefault(p.step, []).append(
            {"seed": p.seed, "successes": p.successes, "trials": p.trials})
    order = [m for m in methods if m in by] + [m for m in by if m not in methods]
    out: dict[str, list[tuple[int, MethodSeeds]]] = {}
    for m in order:
        out[m] = []
        for step in sorted(by[m]):
            pooled: dict[int, list[int]] = {}
            for c in by[m][step]:
                acc = pooled.setdefault(c["seed"], [0, 0])
                acc[0] += c["successes"]
                acc[1] += c["trials"]
            counts = [SeedCount(s, k, n) for s, (k, n) in sorted(pooled.items())]
            out[m].append((step, method_seeds(f"{m}@{step}", counts)))
    return out


CURVE_COLUMNS: tuple[str, ...] = ("method", "step", "seeds", "trials", "total", "ci_low", "ci_high")


def format_curve_csv(curves: dict[str, list[tuple[int, MethodSeeds]]]) -> str:
    """budget_curve.csv: one row per method x checkpoint step, numbers as in summary.csv."""
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(CURVE_COLUMNS)
    for method, rows in curves.items():
        for step, ms in rows:
            w.writerow([method, step, len(ms.counts), ms.trials, format_pct(ms.total),
                        format_pct(ms.ci_low), format_pct(ms.ci_high)])
    return buf.getvalue()
