"""The study verdict's picture (``scripts/study_verdict.py --plot``): one row per planned contrast,
each seed's paired difference as a dot, the mean with its 95 % (thin) and 90 % (thick)
t-intervals, the equivalence band ±margin shaded, and the decision with its Holm p.

Drawn on the report's figure helpers (:mod:`dabi_exp.report.plots`) so it looks like the table's
plots; it lives here because only a study's planned family has rows to draw.
"""

from __future__ import annotations

from dabi_exp.report.plots import agg_figure, png_bytes, series_colour


def render_contrast_plot(rows, margin: float) -> bytes:
    """``rows``: the verdict's family (:class:`dabi_exp.study.study_verdict.FamilyRow`, in the
    plan's order, drawn top to bottom); ``margin``: the equivalence margin in points."""
    if not rows:
        raise ValueError("render_contrast_plot: no contrasts to draw")
    if not margin > 0:
        raise ValueError(f"render_contrast_plot: margin must be positive, got {margin}")
    fig = agg_figure(7.4, 1.3 + 0.85 * len(rows))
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
                ax.hlines(y, ci[0], ci[1], color=series_colour(i), linewidth=width, zorder=4)
                reach = max(reach, abs(ci[0]), abs(ci[1]))
        ax.scatter([c.mean], [y], marker="D", s=40, color=series_colour(i), edgecolors="black", zorder=5)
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
    return png_bytes(fig)
