"""Render a :class:`~dabi_exp.report.aggregate.Collection` as Table II: markdown, CSV, LaTeX, PNG.

Every file is written atomically (tmp file + os.replace), so a reader (or a second writer, e.g.
two sweep jobs finishing together) never sees a half-written table.
"""

from __future__ import annotations

import csv
import io
import math
from pathlib import Path

from dabi_exp.util.atomic_io import atomic_write_bytes, atomic_write_text
from dabi_exp.report.aggregate import Collection
from dabi_exp.report.checkpoints import (
    OPTIMIZER_STEPS,
    budget_curves,
    format_curve_csv,
    has_budget_curve,
    training_step,
)
from dabi_exp.report.paper import PAPER_METHOD_SHORT, PAPER_TRIALS_PER_OBJECT
from dabi_exp.report.plots import render_budget_curve, render_seed_plot
from dabi_exp.report.protocol_notes import selection_notes
from dabi_exp.report.seeds import Comparison, MethodSeeds, format_comparisons_csv, format_summary_csv
from dabi_exp.report.statistics import (
    MAX_EXACT_SEEDS,
    N_BOOTSTRAP,
    N_PERMUTATIONS,
    RESOLVED_BELOW,
    seeds_to_resolve,
    smallest_holm_p,
    smallest_sign_flip_p,
)
from dabi_exp.formats.results import STAGES

# Put-in-Drawer's csv header; a task's own is method, object, trained, <its stages>, total, trials.
CSV_COLUMNS: tuple[str, ...] = (
    "method", "object", "trained", *STAGES, "total", "trials",
)


def _title(column: str) -> str:
    return column.replace("_", " ").capitalize()


def _columns(col: Collection) -> tuple[str, ...]:
    """Table columns: the task's stages, then total (= the last stage, as stages are cumulative)."""
    return (*col.stages, "total")
FILE_NAMES: dict[str, str] = {
    "md": "table2.md", "csv": "table2.csv", "tex": "table2.tex", "png": "table2.png",
    "summary": "summary.csv", "comparisons": "comparisons.csv", "seeds_png": "seeds.png",
}
BUDGET_FILE_NAMES: dict[str, str] = {"budget_png": "budget_curve.png", "budget_csv": "budget_curve.csv"}
GROUP_TITLES = {"trained": "Trained", "untrained": "Untrained", "all": "All"}
DASH = "—"
_PM_TEX = r" \pm "


def _num(x: float) -> str:
    """Percent for humans: integers without decimals, otherwise one decimal."""
    return f"{x:.0f}" if abs(x - round(x)) < 0.05 else f"{x:.1f}"


def _csv_num(x: float) -> str:
    return f"{round(x, 4):g}"


def _ours(mean: dict, std: dict, col: str, pm: str) -> str:
    s = next(reversed(mean)) if col == "total" else col  # total = the last (cumulative) stage
    text = _num(mean[s])
    if std[s] is not None:
        text += f"{pm}{_num(std[s])}"
    return text


def _paper(paper: dict | None, col: str) -> str:
    return DASH if paper is None else _num(paper[col])


def _method_title(method: str, col: Collection) -> str:
    short = PAPER_METHOD_SHORT.get(method) if col.paper_table is not None else None
    return f"{method} ({short})" if short else method


def _caption_lines(col: Collection) -> list[str]:
    return [
        (
            "Cells: ours (paper). Ours = mean ± std across seeds (one run per seed; plain value with "
        "one seed); paper = the paper's Table II (real robot, "
        f"{PAPER_TRIALS_PER_OBJECT} trials per object); {DASH} = no paper numbers for that method. "
        f"Stages are cumulative, so Total = {_title(col.stages[-1])} = full-task success. Mean rows average over the "
        "objects evaluated (the paper's mean over the same objects). table2.csv holds the values "
        "pooled over all trials of all seeds."
        ),
    ] + selection_notes(col.runs)  # e.g. best-val on near-copies of the training data


# --------------------------------------------------------------------------- seed-level numbers


def _ci(lo: float, hi: float, sep: str = "–") -> str:
    return DASH if math.isnan(lo) else f"{_num(lo)}{sep}{_num(hi)}"


def _per_seed(ms: MethodSeeds) -> str:
    return ", ".join(f"{c.seed}: {_num(c.pct)}" for c in ms.counts)


def _p_text(p: float) -> str:
    return DASH if math.isnan(p) else f"{p:.3g}"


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


SEED_SUMMARY_NOTE = (
    "The training seed is the unit: Total = mean over seeds of each seed's full-task success; "
    "95% CI over seeds = two-level bootstrap (seeds, then trials within each seed; "
    f"{N_BOOTSTRAP} resamples, seeded), {DASH} with one seed. With few seeds (under about 5) the "
    "bootstrap interval is too narrow: read it with the per-seed totals. The pooled Wilson "
    "interval treats every trial of every seed as independent, so it is a within-seed figure "
    "that ignores the seed-to-seed spread. Steps = optimizer steps behind the evaluated weights (results.json steps). "
    "Numbers as in summary.csv."
)
COMPARISONS_NOTE = (
    "Diff = mean over the seeds both methods have of (A - B) full-task success, in points; 95% "
    "CI from the paired two-level bootstrap; p = two-sided paired sign-flip permutation test over "
    f"seeds (all 2^n sign patterns up to {MAX_EXACT_SEEDS} seeds, {N_PERMUTATIONS} sampled "
    "beyond), so with n seeds no p can be below 2/2^n (0.5 with 2 seeds, 0.03125 with 6); "
    "p (Holm) = Holm-adjusted over every pair listed. A > B : A < B = the seeds where A's "
    "full-task success was higher : lower (the rest tied). Numbers as in comparisons.csv."
)


def resolution_note(comparisons: list[Comparison]) -> str:
    """What the table's size allows before any number is read: the smallest p and Holm-adjusted
    p this many seeds and pairs can give, and whether any pair can be called resolved at all
    (Holm multiplies the smallest p by the number of pairs, so few seeds and many pairs can make
    that impossible whatever the runs show)."""
    tested = [c for c in comparisons if not math.isnan(c.p_value)]
    if not tested:
        return ""
    n_pairs, n_seeds = len(tested), max(len(c.seeds) for c in tested)
    p_min, holm_min = smallest_sign_flip_p(n_seeds), smallest_holm_p(n_seeds, n_pairs)
    pairs, seeds = ("pair" if n_pairs == 1 else "pairs"), ("seed" if n_seeds == 1 else "seeds")
    text = (f"This table's size: {n_pairs} {pairs} over at most {n_seeds} {seeds}, so no p can be "
            f"below {_p_text(p_min)} and no Holm-adjusted p below {_p_text(holm_min)}")
    if holm_min < RESOLVED_BELOW:
        return text + f"; a pair is called resolved at p (Holm) < {RESOLVED_BELOW:g}."
    need = seeds_to_resolve(n_pairs)
    text += (f": no pair can be called resolved (p (Holm) < {RESOLVED_BELOW:g}) whatever the runs "
             "show; ")
    if need is None:
        return text + f"that takes more than {MAX_EXACT_SEEDS} seeds."
    return text + (f"that takes at least {need} seeds ({n_pairs} x 2/2^{need} = "
                   f"{_p_text(smallest_holm_p(need, n_pairs))}).")


def _wins(c: Comparison) -> str:
    return f"{c.a_higher} : {c.b_higher}" if c.seeds else DASH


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
            f"| {method} | {PAPER_METHOD_SHORT.get(method, DASH)} | {_per_seed(ms)} | "
            f"{_num(ms.total)} | {_ci(ms.ci_low, ms.ci_high)} | {len(ms.counts)} | {s.trials} | "
            f"{_optimizer_steps(col, method)} | {_ci(s.ci_low_pct, s.ci_high_pct)} | "
            f"{DASH if s.paper_total_pct is None else _num(s.paper_total_pct)} |"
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
        p = _p_text(c.p_value) + ("" if c.exact or math.isnan(c.p_value) else " (sampled)")
        out.append(
            f"| {c.method_a} | {c.method_b} | {len(c.seeds)} | {_wins(c)} | "
            f"{DASH if math.isnan(c.diff) else _num(c.diff)} | {_ci(c.ci_low, c.ci_high, ' to ')} | "
            f"{p} | {_p_text(c.p_holm)} |"
        )
    return out


BUDGET_NOTE = (
    "Every evaluated checkpoint of each run (eval/results.json and eval/<name>/results.json); "
    "numbers as in summary.csv, per step. Plot: budget_curve.png; numbers: budget_curve.csv."
)


def _budget_markdown(col: Collection) -> list[str]:
    if not has_budget_curve(col.checkpoints):
        return []
    out = ["", "### Budget curve (full-task success by optimizer steps of the evaluated checkpoint)", "",
           BUDGET_NOTE, "",
           "| Method | Step | Per-seed total [%] (seed: total) | Total [%] | 95% CI over seeds [%] |",
           "|---|---:|---|---:|---:|"]
    for method, rows in budget_curves(col.checkpoints, col.methods).items():
        for i, (step, ms) in enumerate(rows):
            out.append(f"| {method if i == 0 else ''} | {step} | {_per_seed(ms)} | {_num(ms.total)} | "
                       f"{_ci(ms.ci_low, ms.ci_high)} |")
    return out


# --------------------------------------------------------------------------- markdown


def _object_rows(col: Collection, method: str):
    """Table order of one method's object rows: (first row of the method, group, first of group, cell)."""
    first_row = True
    for group in ("trained", "untrained"):
        for i, obj in enumerate(col.objects(method, group)):
            yield first_row, group, i == 0, col.cells[(method, obj)]
            first_row = False


def _mean_rows(col: Collection, method: str):
    """One method's mean rows: (first mean row, group, group aggregate) for trained/untrained/all."""
    groups = [g for g in ("trained", "untrained", "all") if (method, g) in col.groups]
    for i, group in enumerate(groups):
        yield i == 0, group, col.groups[(method, group)]


def format_markdown(collection: Collection, title: str | None = None) -> str:
    """The whole report (table, per-method summary with Wilson CIs, problems) as markdown."""
    col = collection
    COLUMNS = _columns(col)
    title = title or f"Table II — {col.task_title}"
    out = [f"## {title}: success rate per stage [%]", ""]
    if col.empty:
        out += ["No results to table."]
    else:
        out += _caption_lines(col) + [""]
        head = ["Method", "Objects", ""] + [_title(c) for c in COLUMNS] + ["Trials"]
        out.append("| " + " | ".join(head) + " |")
        out.append("|" + "|".join(["---"] * 3 + ["---:"] * (len(COLUMNS) + 1)) + "|")
        for method in col.methods:
            for first_row, group, first_of_group, c in _object_rows(col, method):
                paper = c.paper()
                cells = [f"{_ours(c.mean, c.std, k, ' ± ')} ({_paper(paper, k)})" for k in COLUMNS]
                out.append("| " + " | ".join([
                    f"**{_method_title(method, col)}**" if first_row else "",
                    GROUP_TITLES[group] if first_of_group else "",
                    c.label, *cells, str(c.trials),
                ]) + " |")
            for first_mean, group, g in _mean_rows(col, method):
                cells = [f"{_ours(g.mean, g.std, k, ' ± ')} ({_paper(g.paper, k)})" for k in COLUMNS]
                out.append("| " + " | ".join(["", "*Mean*" if first_mean else "", f"*{GROUP_TITLES[group]}*",
                                              *cells, str(g.trials)]) + " |")
        out += _seed_summary_markdown(col)
        out += _comparisons_markdown(col)
        out += _budget_markdown(col)
    out += ["", "### Failed or missing jobs, errored trials", ""]
    if col.problems:
        out += [f"- {p}" for p in col.problems]
    else:
        out.append("None.")
    return "\n".join(out) + "\n"


# --------------------------------------------------------------------------- csv


def format_csv(collection: Collection) -> str:
    """One row per method × object; stage columns are percent pooled over all trials."""
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(("method", "object", "trained", *collection.stages, "total", "trials"))
    for c in collection.rows():
        w.writerow(
            [c.method, c.object, "true" if c.trained else "false"]
            + [_csv_num(c.pct[s]) for s in collection.stages]
            + [_csv_num(c.total), c.trials]
        )
    return buf.getvalue()


# --------------------------------------------------------------------------- latex

_TEX_ESCAPES = {
    "\\": r"\textbackslash{}", "&": r"\&", "%": r"\%", "$": r"\$", "#": r"\#", "_": r"\_",
    "{": r"\{", "}": r"\}", "~": r"\textasciitilde{}", "^": r"\textasciicircum{}",
}


def tex_escape(text: str) -> str:
    return "".join(_TEX_ESCAPES.get(ch, ch) for ch in str(text)).replace(DASH, "---").replace(
        "–", "--"
    ).replace("±", r"$\pm$")


def format_latex(collection: Collection) -> str:
    col = collection
    COLUMNS = _columns(col)
    n_cols = 3 + len(COLUMNS) + 1
    out = [
        "% Table II reproduction, generated by dabi_exp.report (plain tabular, no extra packages).",
        r"\begin{table*}[t]",
        r"  \centering",
        r"  \caption{" + tex_escape(col.task_title) + r": success rate per stage [\%], ours (paper). "
        + tex_escape(" ".join(_caption_lines(col)).replace("Cells: ours (paper). ", ""))
        + "}",
        r"  \label{tab:table2_reproduction}",
        r"  \begin{tabular}{l|l|l|" + "c" * len(COLUMNS) + "|r}",
        r"    \hline",
        "    Method & \\multicolumn{2}{c|}{Objects} & "
        + " & ".join(_title(c) for c in COLUMNS)
        + r" & Trials \\ \hline \hline",
    ]
    if col.empty:
        out.append(f"    \\multicolumn{{{n_cols}}}{{c}}{{No results to table.}} \\\\ \\hline")
    for method in col.methods:
        rows = list(_object_rows(col, method))
        for n, (first_row, group, first_of_group, c) in enumerate(rows):
            paper = c.paper()
            cells = [
                f"${_ours(c.mean, c.std, k, _PM_TEX)}$ ({tex_escape(_paper(paper, k))})"
                for k in COLUMNS
            ]
            out.append(
                "    "
                + " & ".join([
                    tex_escape(_method_title(method, col)) if first_row else "",
                    GROUP_TITLES[group] if first_of_group else "",
                    tex_escape(c.label), *cells, str(c.trials),
                ])
                + r" \\"
            )
            if n + 1 == len(rows) or rows[n + 1][1] != group:  # a rule under each group
                out.append(r"    \cline{2-" + str(n_cols) + "}")
        for first_mean, group, g in _mean_rows(col, method):
            cells = [
                f"${_ours(g.mean, g.std, k, _PM_TEX)}$ ({tex_escape(_paper(g.paper, k))})"
                for k in COLUMNS
            ]
            out.append(
                "    "
                + " & ".join(["", r"\textit{Mean}" if first_mean else "",
                              r"\textit{" + GROUP_TITLES[group] + "}", *cells, str(g.trials)])
                + r" \\"
            )
        out.append(r"    \hline")
    out += [r"  \end{tabular}", "", r"  \vspace{1ex}", ""]
    if not col.empty:
        out += [
            r"  \begin{tabular}{l|l|l|r|r|r|r|r|r}",
            r"    \hline",
            (
                r"    Method & Paper & Per-seed total [\%] & Total [\%] & 95\% CI over seeds [\%]"
                r" & Seeds & Trials & Pooled Wilson, within-seed [\%] & Paper total [\%]"
                r" \\ \hline \hline"
            ),
        ]
        for method in col.methods:
            s, ms = col.summaries[method], col.statistics.methods[method]
            out.append(
                "    "
                + " & ".join([
                    tex_escape(method), tex_escape(PAPER_METHOD_SHORT.get(method, DASH)),
                    tex_escape(_per_seed(ms)), _num(ms.total),
                    tex_escape(_ci(ms.ci_low, ms.ci_high)), str(len(ms.counts)), str(s.trials),
                    tex_escape(_ci(s.ci_low_pct, s.ci_high_pct)),
                    tex_escape(DASH if s.paper_total_pct is None else _num(s.paper_total_pct)),
                ])
                + r" \\"
            )
        out += [r"    \hline", r"  \end{tabular}", "",
                r"  \raggedright\footnotesize " + tex_escape(SEED_SUMMARY_NOTE), ""]
        if col.statistics.comparisons:
            out += [
                r"  \vspace{1ex}",
                r"  \begin{tabular}{l|l|r|r|r|r|r|r}",
                r"    \hline",
                (r"    A & B & Seeds & A $>$ B : A $<$ B & Diff A$-$B [points] & 95\% CI [points] & $p$ & $p$ (Holm)"
                 r" \\ \hline \hline"),
            ]
            for c in col.statistics.comparisons:
                out.append("    " + " & ".join([
                    tex_escape(c.method_a), tex_escape(c.method_b), str(len(c.seeds)),
                    tex_escape(_wins(c)),
                    tex_escape(DASH if math.isnan(c.diff) else _num(c.diff)),
                    tex_escape(_ci(c.ci_low, c.ci_high, " to ")),
                    tex_escape(_p_text(c.p_value) + ("" if c.exact or math.isnan(c.p_value)
                                                     else " (sampled)")),
                    tex_escape(_p_text(c.p_holm)),
                ]) + r" \\")
            out += [r"    \hline", r"  \end{tabular}", "",
                    r"  \footnotesize " + tex_escape(" ".join(
                        x for x in (COMPARISONS_NOTE, resolution_note(col.statistics.comparisons)) if x))]
    if col.problems:
        out += ["", r"  \vspace{1ex}", r"  \raggedright\footnotesize Failed or missing jobs, errored trials:",
                r"  \begin{itemize}"]
        out += [r"    \item " + tex_escape(p) for p in col.problems]
        out.append(r"  \end{itemize}")
    out.append(r"\end{table*}")
    return "\n".join(out) + "\n"


# --------------------------------------------------------------------------- png


def render_png(collection: Collection) -> bytes:
    """Heatmaps, one column per method (ours on top, the paper's below where it has numbers)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    col = collection
    methods = col.methods
    paper_table = col.paper_table or {}
    stages = col.stages
    with_paper = any(m in paper_table for m in methods)
    n_rows = 2 if with_paper else 1
    max_objs = max((len(col.objects(m)) for m in methods), default=1)
    width = 1.6 + 3.4 * max(1, len(methods))
    height = n_rows * (1.3 + 0.42 * max_objs) + 0.6
    fig = Figure(figsize=(width, height), dpi=110, layout="constrained")
    FigureCanvasAgg(fig)
    if not methods:
        fig.text(0.5, 0.5, "No results to table", ha="center", va="center", fontsize=14)
        buf = io.BytesIO()
        fig.savefig(buf, format="png")
        return buf.getvalue()

    axes = fig.subplots(n_rows, len(methods), squeeze=False)
    same_objects = len({tuple(col.objects(m)) for m in methods}) == 1
    image = None
    for j, method in enumerate(methods):
        objs = col.objects(method)
        n_trained = len(col.objects(method, "trained"))
        labels = [col.cells[(method, o)].label for o in objs]
        ours = [[col.cells[(method, o)].mean[s] for s in stages] for o in objs]
        stds = [[col.cells[(method, o)].std[s] for s in stages] for o in objs]
        s, ms = col.summaries[method], col.statistics.methods[method]
        title = (
            f"{_method_title(method, col)} — ours\n{len(ms.counts)} seed(s), {s.trials} trials, "
            f"total {_num(ms.total)}% [{_ci(ms.ci_low, ms.ci_high)} over seeds]"
        )
        panels = [(axes[0][j], ours, stds, title)]
        if with_paper:
            rows = [col.cells[(method, o)].paper() for o in objs]
            if all(r is not None for r in rows):
                paper = [[r[st] for st in stages] for r in rows]
                panels.append(
                    (axes[1][j], paper, None,
                     f"{PAPER_METHOD_SHORT.get(method, method)} — paper\n{PAPER_TRIALS_PER_OBJECT} trials/object")
                )
            else:
                ax = axes[1][j]
                ax.axis("off")
                ax.text(0.5, 0.5, f"{method}: no paper numbers", ha="center", va="center",
                        transform=ax.transAxes, fontsize=10, color="0.4")
        show_labels = j == 0 or not same_objects
        for ax, values, spread, ttl in panels:
            image = ax.imshow(values, cmap="RdYlGn", vmin=0, vmax=100, aspect="auto")
            ax.set_xticks(range(len(stages)), [_title(st) for st in stages], fontsize=9)
            ax.set_yticks(range(len(objs)), labels if show_labels else [], fontsize=9)
            ax.tick_params(length=0)
            ax.set_title(ttl, fontsize=9)
            for r in range(len(objs)):
                for c in range(len(stages)):
                    text = _num(values[r][c])
                    if spread is not None and spread[r][c] is not None:
                        text += f"\n±{_num(spread[r][c])}"
                    ax.text(c, r, text, ha="center", va="center", fontsize=8, color="black")
            if 0 < n_trained < len(objs):
                ax.axhline(n_trained - 0.5, color="black", linewidth=2)
            for r, o in enumerate(objs if show_labels else []):
                if not col.cells[(method, o)].trained:
                    ax.get_yticklabels()[r].set_fontstyle("italic")
    if image is not None:
        cbar = fig.colorbar(image, ax=axes.ravel().tolist(), fraction=0.025, pad=0.01)
        cbar.set_label("success [%]")
    fig.suptitle(f"Table II — {col.task_title}, success per cumulative stage "
                 "(untrained objects in italics, below the line)", fontsize=10)
    buf = io.BytesIO()
    fig.savefig(buf, format="png")
    return buf.getvalue()


# --------------------------------------------------------------------------- all files


def write_tables(collection: Collection, out_dir) -> dict[str, Path]:
    """Write table2.md, table2.csv, table2.tex, table2.png, summary.csv, comparisons.csv and
    seeds.png into ``out_dir`` (created if needed), and budget_curve.png / budget_curve.csv when
    some method has results at 2+ checkpoint steps; each atomically. Returns ``{key: path}`` (keys
    md, csv, tex, png, summary, comparisons, seeds_png[, budget_png, budget_csv])."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    paths = {k: out_dir / name for k, name in FILE_NAMES.items()}
    col = collection
    atomic_write_text(paths["md"], format_markdown(col))
    atomic_write_text(paths["csv"], format_csv(col))
    atomic_write_text(paths["tex"], format_latex(col))
    atomic_write_bytes(paths["png"], render_png(col))
    atomic_write_text(paths["summary"], format_summary_csv(col.statistics))
    atomic_write_text(paths["comparisons"], format_comparisons_csv(col.statistics))
    atomic_write_bytes(paths["seeds_png"], render_seed_plot(
        col.statistics.methods,
        {m: col.summaries[m].paper_total_pct for m in col.methods},
    ))
    if has_budget_curve(col.checkpoints):
        curves = budget_curves(col.checkpoints, col.methods)
        paths["budget_png"] = out_dir / BUDGET_FILE_NAMES["budget_png"]
        paths["budget_csv"] = out_dir / BUDGET_FILE_NAMES["budget_csv"]
        atomic_write_bytes(paths["budget_png"], render_budget_curve(curves))
        atomic_write_text(paths["budget_csv"], format_curve_csv(curves))
    return paths


def run_table(run_dir, write_files: bool = True) -> str:
    """Table II of one run dir as markdown (for the train app to print); with ``write_files`` the
    table2.* files (and summary / comparisons / plots, see :func:`write_tables`) are also written
    into the run dir. Never raises for bad results: they are
    listed under "Failed or missing jobs" in the returned text."""
    from dabi_exp.report.aggregate import collect

    collection = collect([Path(run_dir)])
    if write_files and Path(run_dir).is_dir():
        write_tables(collection, run_dir)
    return format_markdown(collection, title=f"Table II — {collection.task_title} ({Path(run_dir).name})")
