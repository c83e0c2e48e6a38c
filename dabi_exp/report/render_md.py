"""Table II as markdown (``table2.md``, and what the train and table apps print): the table of
stages, the per-seed summary, the paired comparisons, the tests against a floor (blind replay) and,
when there is one, the budget curve."""

from __future__ import annotations

import math

from dabi_exp.report.aggregate import Collection
from dabi_exp.report.checkpoints import OPTIMIZER_STEPS, budget_curves, has_budget_curve, training_step
from dabi_exp.report.paper import PAPER_METHOD_SHORT
from dabi_exp.report.render_parts import (
    COMPARISONS_NOTE,
    DASH,
    FLOOR_TESTS_NOTE,
    GROUP_TITLES,
    SEED_SUMMARY_NOTE,
    caption_lines,
    ci_text,
    mean_rows,
    method_title,
    object_rows,
    ours_text,
    p_text,
    paper_text,
    pct_text,
    per_seed_text,
    resolution_note,
    stage_title,
    table_columns,
    wins_text,
)

BUDGET_NOTE = (
    "Every evaluated checkpoint of each run (eval/results.json and eval/<name>/results.json); "
    "numbers as in summary.csv, per step. Plot: budget_curve.png; numbers: budget_curve.csv."
)


def _optimizer_steps(col: Collection, method: str) -> str:
    """Optimizer steps behind the method's evaluated weights (results.json ``steps``), as a value
    or a range over its seeds."""
    values = []
    for run in col.runs:
        if run.method == method:
            try:
                v = training_step(run.data, OPTIMIZER_STEPS, run.path)
            except ValueError:  # already named under the problems
                v = None
            if v is not None:
                values.append(v)
    if not values:
        return DASH
    lo, hi = min(values), max(values)
    return str(lo) if lo == hi else f"{lo}–{hi}"


def _seed_summary_markdown(col: Collection) -> list[str]:
    out = ["", "### Full-task success per method (the training seed is the unit)", "",
           SEED_SUMMARY_NOTE, ""]
    out.append(
        "| Method | Paper | Per-seed total [%] (seed: total) | Total [%] | 95% CI over seeds [%] "
        "| Seeds | Trials | Steps | Pooled Wilson 95% CI, within-seed [%] | Paper total [%] |"
    )
    out.append("|---|---|---|---:|---:|---:|---:|---:|---:|---:|")
    for method in col.methods:
        s, ms = col.summaries[method], col.statistics.methods[method]
        out.append(
            f"| {method} | {PAPER_METHOD_SHORT.get(method, DASH)} | {per_seed_text(ms)} | "
            f"{pct_text(ms.total)} | {ci_text(ms.ci_low, ms.ci_high)} | {len(ms.counts)} | {s.trials} | "
            f"{_optimizer_steps(col, method)} | {ci_text(s.ci_low_pct, s.ci_high_pct)} | "
            f"{DASH if s.paper_total_pct is None else pct_text(s.paper_total_pct)} |"
        )
    return out


def _comparisons_markdown(col: Collection) -> list[str]:
    comparisons = col.statistics.comparisons
    if not comparisons:
        return []
    out = ["", "### Paired comparisons over seeds", "", COMPARISONS_NOTE, ""]
    note = resolution_note(comparisons)
    if note:
        out += [note, ""]
    out.append("| A | B | Seeds | A > B : A < B | Diff A − B [points] | 95% CI [points] | p | p (Holm) |")
    out.append("|---|---|---:|---:|---:|---:|---:|---:|")
    for c in comparisons:
        p = p_text(c.p_value) + ("" if c.exact or math.isnan(c.p_value) else " (sampled)")
        out.append(
            f"| {c.method_a} | {c.method_b} | {len(c.seeds)} | {wins_text(c)} | "
            f"{DASH if math.isnan(c.diff) else pct_text(c.diff)} | {ci_text(c.ci_low, c.ci_high, ' to ')} | "
            f"{p} | {p_text(c.p_holm)} |"
        )
    return out


def _floor_tests_markdown(col: Collection) -> list[str]:
    tests = col.statistics.floor_tests
    if not tests:
        return []
    out = ["", "### Against the floor, trial by trial", "", FLOOR_TESTS_NOTE, "",
           "| Method | Floor | Seeds | Method: full task | Floor: full task | Diff [points] | p | p (Holm) |",
           "|---|---|---:|---:|---:|---:|---:|---:|"]
    for t in tests:
        out.append(
            f"| {t.method} | {t.floor} | {len(t.seeds)} | {t.successes}/{t.trials} | "
            f"{t.floor_successes}/{t.floor_trials} | {DASH if math.isnan(t.diff) else pct_text(t.diff)} | "
            f"{p_text(t.p_value)} | {p_text(t.p_holm)} |"
        )
    return out


def _budget_markdown(col: Collection) -> list[str]:
    if not has_budget_curve(col.checkpoints):
        return []
    out = ["", "### Budget curve (full-task success by optimizer steps of the evaluated checkpoint)", "",
           BUDGET_NOTE, "",
           "| Method | Step | Per-seed total [%] (seed: total) | Total [%] | 95% CI over seeds [%] |",
           "|---|---:|---|---:|---:|"]
    for method, rows in budget_curves(col.checkpoints, col.methods).items():
        for i, (step, ms) in enumerate(rows):
            out.append(f"| {method if i == 0 else ''} | {step} | {per_seed_text(ms)} | {pct_text(ms.total)} | "
                       f"{ci_text(ms.ci_low, ms.ci_high)} |")
    return out


def format_markdown(collection: Collection, title: str | None = None) -> str:
    """The whole report (table, per-method summary with Wilson CIs, problems) as markdown."""
    col = collection
    COLUMNS = table_columns(col)
    title = title or f"Table II — {col.task_title}"
    out = [f"## {title}: success rate per stage [%]", ""]
    if col.empty:
        out += ["No results to table."]
    else:
        out += caption_lines(col) + [""]
        head = ["Method", "Objects", ""] + [stage_title(c) for c in COLUMNS] + ["Trials"]
        out.append("| " + " | ".join(head) + " |")
        out.append("|" + "|".join(["---"] * 3 + ["---:"] * (len(COLUMNS) + 1)) + "|")
        for method in col.methods:
            for first_row, group, first_of_group, c in object_rows(col, method):
                paper = c.paper()
                cells = [f"{ours_text(c.mean, c.std, k, ' ± ')} ({paper_text(paper, k)})" for k in COLUMNS]
                out.append("| " + " | ".join([
                    f"**{method_title(method, col)}**" if first_row else "",
                    GROUP_TITLES[group] if first_of_group else "",
                    c.label, *cells, str(c.trials),
                ]) + " |")
            for first_mean, group, g in mean_rows(col, method):
                cells = [f"{ours_text(g.mean, g.std, k, ' ± ')} ({paper_text(g.paper, k)})" for k in COLUMNS]
                out.append("| " + " | ".join(["", "*Mean*" if first_mean else "", f"*{GROUP_TITLES[group]}*",
                                              *cells, str(g.trials)]) + " |")
        out += _seed_summary_markdown(col)
        out += _comparisons_markdown(col)
        out += _floor_tests_markdown(col)
        out += _budget_markdown(col)
    out += ["", "### Failed or missing jobs, errored trials", ""]
    if col.problems:
        out += [f"- {p}" for p in col.problems]
    else:
        out.append("None.")
    return "\n".join(out) + "\n"
