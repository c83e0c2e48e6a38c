"""Plots to read at a glance (matplotlib, PNG bytes; the Agg canvas, no display needed).

- :func:`render_seed_plot` (``seeds.png``): per method, one dot per training seed (its
  full-task success), the mean over seeds as a bar and the seed-aware 95 % interval (two-level
  bootstrap) as a whisker; the paper's total as a grey diamond where it has one.
- :func:`render_budget_curve` (``budget_curve.png``): full-task success against the optimizer
  step of the evaluated checkpoint, one line per method (mean over seeds, interval as a band,
  each seed as a thin line); drawn only when some method has results at 2+ steps.
- :func:`render_contrast_plot` (the study verdict's ``--plot``): one row per planned contrast,
  each seed's paired difference as a dot, the mean with its 95 % (thin) and 90 % (thick)
  t-intervals, the equivalence band ±margin shaded, and the decision with its Holm p.
"""

from __future__ import annotations

import io
import math

from dabi_exp.report.paper import PAPER_METHOD_SHORT
from dabi_exp.report.seeds import MethodSeeds


def _figure(width: float, height: float):
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(width, height), dpi=110, layout="constrained")
    FigureCanvasAgg(fig)
    return fig


def _png(fig) -> bytes:
    buf = io.BytesIO()
    fig.savefig(buf, format="png")
    return buf.getvalue()


def _colour(i: int):
    from matplotlib import colormaps

    return colormaps["tab10"](i % 10)


def _label(method: str) -> str:
    short = PAPER_METHOD_SHORT.get(method)
    return f"{method}\n({short})" if short else method


def render_seed_plot(methods: dict[str, MethodSeeds], paper_totals: dict[str, float | None]) -> bytes:
    """``methods``: the seed-level numbers per method in table order; ``paper_totals``: the
    paper's total over the same objects (None: no paper number)."""
    names = list(methods)
    fig = _figure(1.6 + 1.25 * max(1, len(names)), 4.2)
    ax = fig.add_subplot()
    if not names:
        ax.axis("off")
        ax.text(0.5, 0.5, "No results to plot", ha="center", va="center", fontsize=14)
        return _png(fig)
    paper_labelled = False
    for i, name in enumerate(names):
        m = methods[name]
        colour = _colour(i)
        n = len(m.counts)
        # spread the dots sideways so equal totals stay visible; the seed number labels each dot
        offsets = [0.0] if n == 1 else [-0.18 + 0.36 * j / (n - 1) for j in range(n)]
        for dx, c in zip(offsets, m.counts):
            ax.scatter(i + dx, c.pct, s=28, color=colour, alpha=0.85, zorder=3, edgecolors="none")
            if n <= 12:
                ax.annotate(str(c.seed), (i + dx, c.pct), xytext=(3, 2), textcoords="offset points",
                            fontsize=6, color="0.35")
        ax.hlines(m.total, i - 0.3, i + 0.3, color="black", linewidth=2, zorder=4)
        ax.annotate(f"{m.total:.0f}", (i - 0.3, m.total), xytext=(-2, 0), textcoords="offset points",
                    ha="right", va="center", fontsize=7, fontweight="bold")
        if not math.isnan(m.ci_low):
            ax.vlines(i + 0.33, m.ci_low, m.ci_high, color="black", linewidth=1.2, zorder=4)
            ax.hlines([m.ci_low, m.ci_high], i + 0.29, i + 0.37, color="black", linewidth=1.2)
        paper = paper_totals.get(name)
        if paper is not None:
            ax.scatter(i - 0.38, paper, marker="D", s=30, facecolors="none", edgecolors="0.45",
                       zorder=3, label=None if paper_labelled else "paper (real robot)")
            paper_labelled = True
    ax.set_xticks(range(len(names)), [_label(n) for n in names], fontsize=8)
    ax.set_xlim(-0.6, len(names) - 0.4)
    ax.set_ylim(-3, 103)
    ax.set_ylabel("full-task success per seed [%]")
    ax.grid(axis="y", alpha=0.3)
    ax.set_title("Dots: one training seed each (number = seed). Bar: mean over seeds.\n"
                 "Whisker: 95% interval, bootstrap over seeds then trials (needs 2+ seeds).",
                 fontsize=8)
    if paper_labelled:
        ax.legend(fontsize=7, loc="upper right", handletextpad=0.2)
    return _png(fig)


def render_budget_curve(curves: dict[str, list[tuple[int, MethodSeeds]]]) -> bytes:
    """``curves``: per method, (optimizer step, seed-level numbers at that step) ascending."""
    fig = _figure(6.4, 4.2)
    ax = fig.add_subplot()
    for i, (method, rows) in enumerate(curves.items()):
        colour = _colour(i)
        steps = [s for s, _ in rows]
        ax.plot(steps, [m.total for _, m in rows], "-o", color=colour, markersize=4, linewidth=1.8,
                label=f"{method} ({max(len(m.counts) for _, m in rows)} seed(s))")
        lo = [m.ci_low for _, m in rows]
        if any(not math.isnan(x) for x in lo):
            ax.fill_between(steps, lo, [m.ci_high for _, m in rows], color=colour, alpha=0.15,
                            linewidth=0)
        seeds = sorted({c.seed for _, m in rows for c in m.counts})
        for seed in seeds:
            xs = [s for s, m in rows if m.count(seed) is not None]
            ys = [m.count(seed).pct for _, m in rows if m.count(seed) is not None]
            ax.plot(xs, ys, "-", color=colour, alpha=0.3, linewidth=0.7)
    ax.set_xlabel("optimizer steps of the evaluated checkpoint")
    ax.set_ylabel("full-task success [%]")
    ax.set_ylim(-3, 103)
    ax.grid(alpha=0.3)
    ax.set_title("Budget curve: mean over seeds (band: 95% two-level bootstrap interval; "
                 "thin lines: single seeds)", fontsize=8)
    ax.legend(fontsize=7)
    return _png(fig)


def render_contrast_plot(rows, margin: float) -> bytes:
    """``rows``: the verdict's family (:class:`dabi_exp.study.study_verdict.FamilyRow`, in the
    plan's order, drawn top to bottom); ``margin``: the equivalence margin in points."""
    if not rows:
        raise ValueError("render_contrast_plot: no contrasts to draw")
    if not margin > 0:
        raise ValueError(f"render_contrast_plot: margin must be positive, got {margin}")
    fig = _figure(7.4, 1.3 + 0.85 * len(rows))
    ax = fig.add_subplot()
    # the equivalence band first, so everything else draws over it
    ax.axvspan(-margin, margin, color="tab:green", alpha=0.12, linewidth=0,
               label=f"equivalence: within ±{margin:g} points")
    ax.axvline(0, color="0.3", linewidth=0.8)
    reach = margin
    for i, row in enumerate(rows):
        y = len(rows) - 1 - i
        c = row.contrast
        n = len(c.differences)
        # seeds with equal differences would hide each other: spread them vertically a little
        offsets = [0.0] if n == 1 else [-0.22 + 0.44 * j / (n - 1) for j in range(n)]
        ax.scatter(c.differences, [y + dy for dy in offsets], s=16, color="0.45", alpha=0.8,
                   edgecolors="none", zorder=3, label="one training seed" if i == 0 else None)
        # the 95 % interval thin and the narrower 90 % one thick over it, so both show
        for ci, width in ((c.ci95, 1.2), (c.ci90, 3.5)):
            if ci is not None:
                ax.hlines(y, ci[0], ci[1], color=_colour(i), linewidth=width, zorder=4)
                reach = max(reach, abs(ci[0]), abs(ci[1]))
        ax.scatter([c.mean], [y], marker="D", s=40, color=_colour(i), edgecolors="black", zorder=5)
        reach = max(reach, *(abs(d) for d in c.differences))
        ax.annotate(f"{c.mean:+.1f}  {row.decision}\nHolm p = {row.p_holm:.3f}, {n} seeds",
                    (1.01, y), xycoords=("axes fraction", "data"), va="center", fontsize=7)
    ax.set_yticks(range(len(rows)), [r.name for r in reversed(rows)], fontsize=8)
    ax.set_ylim(-0.6, len(rows) - 0.4)
    lim = min(100.0, 1.1 * reach)
    ax.set_xlim(-lim, lim)
    ax.set_xlabel("paired difference in full-task success [points]")
    ax.grid(axis="x", alpha=0.3)
    ax.set_title("Diamond: mean over seeds. Thin bar: 95% t-interval; thick: 90% "
                 "(inside the band = equivalent).", fontsize=8)
    # below the axes: inside, it would cover a seed's dot
    fig.legend(fontsize=7, loc="outside lower center", ncol=2, frameon=False)
    return _png(fig)
