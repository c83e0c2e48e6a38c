"""Table II as CSV (``table2.csv``): one row per method x object, each stage in percent pooled
over all trials of all seeds. The per-seed numbers are ``summary.csv`` (:mod:`.seeds`)."""

from __future__ import annotations

import csv
import io

from dabi_exp.formats.results import STAGES
from dabi_exp.report.aggregate import Collection

# Put-in-Drawer's csv header; a task's own is method, object, trained, <its stages>, total, trials.
CSV_COLUMNS: tuple[str, ...] = (
    "method", "object", "trained", *STAGES, "total", "trials",
)


def _csv_num(x: float) -> str:
    return f"{round(x, 4):g}"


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
