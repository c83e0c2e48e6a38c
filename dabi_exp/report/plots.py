"""Plots to read at a glance (matplotlib, PNG bytes; the Agg canvas, no display needed).

- :func:`render_seed_plot` (``seeds.png``): per method, one dot per training seed (its
  full-task success), the mean over seeds as a bar and the seed-aware 95 % interval (two-level
  bootstrap) as a whisker; the paper's total as a grey diamond where it has one.
- :func:`render_budget_curve` (``budget_curve.png``): full-task success against the optimizer
  step of the evaluated checkpoint, one line per method (mean over seeds, interval as a band,
  each seed as a thin line); drawn only when some method has results at 2+ steps.

:func:`agg_figure`, :func:`png_bytes` and :func:`series_colour` are the figure, its bytes and the
colour of the i-th series that every plot shares; public, as a study's own plots draw on them too.
"""

from __future__ import annotations

import io
import math

from dabi_exp.report.paper import PAPER_METHOD_SHORT
from dabi_exp.report.seeds import MethodSeeds


def agg_figure(width: float, height: float):
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(width, height), dpi=110, layout="constrained")
    FigureCanvasAgg(fig)
    return fig


def png_bytes(fig) -> bytes:
    buf = io.BytesIO()
    fig.savefig(buf, format="png")
    return buf.getvalue()


def series_colour(i: int):
    from matplotlib import colormaps

    return colormaps["tab10"](i % 10)


def _label(method: str) -> str:
    short = PAPER_METHOD_SHORT.get(method)
    return f"{method}\n({short})" if short else method


def render_seed_plot(methods: dict[str, MethodSeeds], paper_totals: dict[str, float | None]) -> bytes:
    """``methods``: the seed-level numbers per method in table order; ``paper_totals``: the
    paper's total over the same objects (None: no paper number)."""
    names = list(methods)
    fig = agg_figure(1.6 + 1.25 * max(1, len(names)), 4.2)
    ax = fig.add_subplot()
    if not names:
        ax.axis("off")
        ax.text(0.5, 0.5, "No results to plot", ha="center", va="center", fontsize=14)
        return png_bytes(fig)
    paper_labelled = False
    for i, name in enumerate(names):
        m = methods[name]
        colour = series_colour(i)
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
    return png_bytes(fig)


def render_budget_curve(curves: dict[str, list[tuple[int, MethodSeeds]]]) -> bytes:
    """``curves``: per method, (optimizer step, seed-level numbers at that step) ascending."""
    fig = agg_figure(6.4, 4.2)
    ax = fig.add_subplot()
    for i, (method, rows) in enumerate(curves.items()):
        colour = series_colour(i)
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
    return png_bytes(fig)
