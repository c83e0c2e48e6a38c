"""``python -m dabi_exp.table DIR [DIR ...] [--out OUT]``: Table II from run and sweep dirs.

Aggregates every job found (a DIR may be a run dir, a sweep dir or a results.json), writes
table2.md / .csv / .tex / .png, summary.csv, comparisons.csv (statistics with the training seed as
unit), floor_tests.csv (each trained method against blind replay on its own trials), seeds.png
and, when runs were evaluated at several checkpoints, budget_curve.png / .csv into OUT (default:
the single DIR given, else the current dir), prints the markdown table and the failed / missing
jobs. Exit code 0 when at least one job was tabled, 2 when none was or a DIR does not exist.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from dabi_exp.report.aggregate import collect
from dabi_exp.report.render import write_tables

EXIT_OK = 0
EXIT_NOTHING = 2


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="python -m dabi_exp.table",
        description="Aggregate run / sweep dirs into the paper's Table II "
        "(table2.md, table2.csv, table2.tex, table2.png), statistics over seeds (summary.csv, "
        "comparisons.csv), tests against a floor (floor_tests.csv) and plots (seeds.png, "
        "budget_curve.png).",
    )
    p.add_argument("dirs", nargs="+", type=Path, metavar="DIR",
                   help="run dir (has eval/results.json), sweep dir (hydra.sweep.dir), "
                   "or a results.json file")
    p.add_argument("--out", type=Path, default=None,
                   help="where to write the tables (default: the single DIR given, else cwd)")
    return p


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    missing = [d for d in args.dirs if not d.exists()]
    if missing:
        for d in missing:
            print(f"error: {d}: no such file or directory", file=sys.stderr)
        return EXIT_NOTHING
    if args.out is not None:
        out = args.out
    elif len(args.dirs) == 1:
        out = args.dirs[0] if args.dirs[0].is_dir() else args.dirs[0].parent
    else:
        out = Path.cwd()

    collection = collect(args.dirs, relative_to=out)
    if collection.empty:
        print("error: no job could be tabled (no valid eval/results.json found in "
              f"{', '.join(map(str, args.dirs))})", file=sys.stderr)
        for p in collection.problems:
            print(f"  - {p}", file=sys.stderr)
        return EXIT_NOTHING

    paths = write_tables(collection, out)
    print(_markdown_for_terminal(paths["md"]))
    if collection.problems:
        print(f"{len(collection.problems)} problem(s): failed, missing or invalid jobs were left "
              "out (listed above)", file=sys.stderr)
    print(f"tabled {len(collection.runs)} run(s); wrote " + ", ".join(str(p) for p in paths.values()))
    return EXIT_OK


def _markdown_for_terminal(md_path: Path) -> str:
    return md_path.read_text(encoding="utf-8").rstrip("\n")


if __name__ == "__main__":
    sys.exit(main())
