"""Table II as a figure (``table2.png``): per method a heatmap of success per object and stage,
ours on top and the paper's below where it has numbers (matplotlib's Agg canvas, no display)."""

from __future__ import annotations

import io

from dabi_exp.report.aggregate import Collection
from dabi_exp.report.paper import PAPER_METHOD_SHORT, PAPER_TRIALS_PER_OBJECT
from dabi_exp.report.render_parts import ci_text, method_title, pct_text, stage_title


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
            f"{method_title(method, col)} — ours\n{len(ms.counts)} seed(s), {s.trials} trials, "
            f"total {pct_text(ms.total)}% [{ci_text(ms.ci_low, ms.ci_high)} over seeds]"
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
            ax.set_xticks(range(len(stages)), [stage_title(st) for st in stages], fontsize=9)
            ax.set_yticks(range(len(objs)), labels if show_labels else [], fontsize=9)
            ax.tick_params(length=0)
            ax.set_title(ttl, fontsize=9)
            for r in range(len(objs)):
                for c in range(len(stages)):
                    text = pct_text(values[r][c])
                    if spread is not None and spread[r][c] is not None:
                        text += f"\n±{pct_text(spread[r][c])}"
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
