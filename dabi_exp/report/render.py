"""Render a :class:`~dabi_exp.report.aggregate.Collection` as Table II in every format at once.

One module per format writes its text or bytes: :mod:`.render_md` (table2.md), :mod:`.render_csv`
(table2.csv), :mod:`.render_tex` (table2.tex), :mod:`.render_png` (table2.png), all taking their
cells from :mod:`.render_parts`; summary.csv / comparisons.csv / floor_tests.csv / seeds.png come
from :mod:`.seeds` and :mod:`.plots`, the budget curve from :mod:`.checkpoints`. This module
writes them all (:func:`write_tables`) and keeps the names callers import from ``dabi_exp.report.render``.

Every file is written atomically (tmp file + os.replace), so a reader (or a second writer, e.g.
two sweep jobs finishing together) never sees a half-written table.
"""

from __future__ import annotations

from pathlib import Path

from dabi_exp.report.aggregate import Collection
from dabi_exp.report.checkpoints import budget_curves, format_curve_csv, has_budget_curve
from dabi_exp.report.plots import render_budget_curve, render_seed_plot
from dabi_exp.report.render_csv import CSV_COLUMNS, format_csv
from dabi_exp.report.render_md import format_markdown
from dabi_exp.report.render_parts import resolution_note
from dabi_exp.report.render_png import render_png
from dabi_exp.report.render_tex import format_latex, tex_escape
from dabi_exp.report.seeds import format_comparisons_csv, format_floor_tests_csv, format_summary_csv
from dabi_exp.util.atomic_io import atomic_write_bytes, atomic_write_text

__all__ = [
    "BUDGET_FILE_NAMES",
    "CSV_COLUMNS",
    "FILE_NAMES",
    "format_csv",
    "format_latex",
    "format_markdown",
    "render_png",
    "resolution_note",
    "run_table",
    "tex_escape",
    "write_tables",
]

FILE_NAMES: dict[str, str] = {
    "md": "table2.md", "csv": "table2.csv", "tex": "table2.tex", "png": "table2.png",
    "summary": "summary.csv", "comparisons": "comparisons.csv", "seeds_png": "seeds.png",
}
BUDGET_FILE_NAMES: dict[str, str] = {"budget_png": "budget_curve.png", "budget_csv": "budget_curve.csv"}
FLOOR_FILE_NAME = "floor_tests.csv"


def write_tables(collection: Collection, out_dir) -> dict[str, Path]:
    """Write table2.md, table2.csv, table2.tex, table2.png, summary.csv, comparisons.csv and
    seeds.png into ``out_dir`` (created if needed), floor_tests.csv when a method is a floor (blind
    replay), and budget_curve.png / budget_curve.csv when some method has results at 2+ checkpoint
    steps; each atomically. Returns ``{key: path}`` (keys md, csv, tex, png, summary, comparisons,
    seeds_png[, floor_tests][, budget_png, budget_csv])."""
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
    floor_path = out_dir / FLOOR_FILE_NAME
    if col.statistics.floor_tests:
        paths["floor_tests"] = floor_path
        atomic_write_text(floor_path, format_floor_tests_csv(col.statistics))
    else:
        floor_path.unlink(missing_ok=True)  # a table re-made without a floor keeps no stale tests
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
