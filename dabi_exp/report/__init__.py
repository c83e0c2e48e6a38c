"""Aggregation and Table II reports of results files (a study's own analysis is :mod:`dabi_exp.study`).

- :mod:`dabi_exp.formats.results` (beside :mod:`dabi_exp.formats.recording`, shared by evaluation and report):
  the ``eval/results.json`` schema (validate / make_cumulative / write / load), re-exported here;
- :mod:`.paper`: the paper's Table II as data;
- :mod:`.aggregate`: run / sweep dirs -> :class:`~.aggregate.Collection` (numbers, problems);
- :mod:`.statistics`: two-level bootstrap, paired sign-flip test, Holm (the seed as unit);
- :mod:`.seeds`: per-seed full-task success, summary.csv, comparisons.csv and floor_tests.csv;
- :mod:`.checkpoints`: the primary endpoint vs further checkpoints of a run (budget curve);
- :mod:`.plots`: seeds.png and budget_curve.png;
- :mod:`.render_md`, :mod:`.render_csv`, :mod:`.render_tex`, :mod:`.render_png`: Table II in one
  format each (table2.md / .csv / .tex / .png), their shared cells and notes in :mod:`.render_parts`;
- :mod:`.render`: writes every format and every file above at once (:func:`~.render.write_tables`);
- :mod:`.discovery`: the run and job dirs under the paths given; :mod:`.protocol_notes`: what a
  protocol's selection adds to the caption; :mod:`.pairing`: the view app's picture of a pairing;
- :mod:`.callback`: the Hydra callback writing the sweep's tables (imports hydra; not re-exported).
"""

from dabi_exp.report.aggregate import Collection, collect, wilson_interval
from dabi_exp.report.render import format_markdown, run_table, write_tables
from dabi_exp.formats.results import (
    STAGES,
    load_results,
    make_cumulative,
    validate_results,
    write_results,
)

__all__ = [
    "STAGES",
    "Collection",
    "collect",
    "format_markdown",
    "load_results",
    "make_cumulative",
    "run_table",
    "validate_results",
    "wilson_interval",
    "write_results",
    "write_tables",
]
