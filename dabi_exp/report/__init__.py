"""Aggregation and Table II reports of results files.

- :mod:`dabi_exp.formats.results` (beside :mod:`dabi_exp.formats.recording`, shared by evaluation and report):
  the ``eval/results.json`` schema (validate / make_cumulative / write / load), re-exported here;
- :mod:`.paper`: the paper's Table II as data;
- :mod:`.aggregate`: run / sweep dirs -> :class:`~.aggregate.Collection` (numbers, problems);
- :mod:`.statistics`: two-level bootstrap, paired sign-flip test, Holm (the seed as unit);
- :mod:`.seeds`: per-seed full-task success, summary.csv and comparisons.csv;
- :mod:`.checkpoints`: the primary endpoint vs further checkpoints of a run (budget curve);
- :mod:`.plots`: seeds.png and budget_curve.png;
- :mod:`.render`: table2.md / .csv / .tex / .png and every file above;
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
