"""The second study's verdict for one protocol, as docs/results/study/PLAN.md fixes it.

    python scripts/study_verdict.py docs/results/study/table2_equal/runs [--out verdict.json]
    python scripts/study_verdict.py docs/results/study/timing_harsh/runs --contrast nearest dabi

Finds every archived job under the given dirs (the table app's discovery) and prints, from the
full-task success of each (method, seed):
- primary: each contrast of the family (default dabi - forward, dabi - downsample,
  forward - downsample; ``--contrast A B`` gives a family of one) as the mean paired difference in
  points with its 95 % t-interval, the exact sign-flip p, the p Holm-adjusted over the family, and
  the plan's decision (better / worse / equivalent within ±10 / not resolved with the minimum
  detectable difference);
- secondary: the Cochran–Mantel–Haenszel test stratified by seed for the same contrasts, and, for
  ``noise`` and ``replay`` when present, the paired contrast and CMH against each trained method.
Writes the same as JSON (atomically) with ``--out``, and the primary family as a picture (each
seed's difference, the intervals, the ±margin band, the decisions) with ``--plot``. Exit 2 when a
method of the family has fewer than 2 seeds, or a (method, seed) has two jobs.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from dabi_exp.formats.results import result_stages  # noqa: E402
from dabi_exp.report.discovery import find_runs  # noqa: E402
from dabi_exp.study.contrast_plot import render_contrast_plot  # noqa: E402
from dabi_exp.study.seed_contrast import seed_contrast  # noqa: E402
from dabi_exp.study.study_verdict import PRIMARY, cmh_for, primary_family  # noqa: E402
from dabi_exp.util.atomic_io import atomic_write_bytes, atomic_write_text  # noqa: E402

SECONDARY_ARMS = ("noise", "replay")


def full_task_counts(runs) -> tuple[dict[str, dict[int, tuple[int, int]]], list[str]]:
    """method -> seed -> (trials completing the last stage, trials), and the problems found."""
    out: dict[str, dict[int, tuple[int, int]]] = {}
    problems = []
    for run in runs:
        mine = out.setdefault(run.method, {})
        if run.seed in mine:
            problems.append(f"{run.method} seed {run.seed}: two jobs (one is {run.job_dir}); keep one")
            continue
        last = result_stages(run.data, where=str(run.path))[-1]
        trials = [t for o in run.data["objects"] for t in o["trials"]]
        mine[run.seed] = (sum(bool(t["stages"][last]) for t in trials), len(trials))
    return out, problems


def fmt_ci(ci) -> str:
    return "—" if ci is None else f"[{ci[0]:+.1f}, {ci[1]:+.1f}]"


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("dirs", nargs="+", type=Path)
    ap.add_argument("--contrast", nargs=2, metavar=("A", "B"), default=None,
                    help="a family of one contrast A - B instead of the plan's three")
    ap.add_argument("--margin", type=float, default=10.0, help="equivalence margin, points")
    ap.add_argument("--out", type=Path, default=None, help="JSON to write (default: none)")
    ap.add_argument("--plot", type=Path, default=None, help="PNG of the primary family to write (default: none)")
    args = ap.parse_args(argv)
    if args.plot is not None and args.plot.suffix.lower() != ".png":
        ap.error(f"--plot {args.plot}: the picture is a PNG; give a path ending in .png")
    runs, problems = find_runs(args.dirs)
    counts, more = full_task_counts(runs)
    problems += more
    for p in problems:
        print(f"warning: {p}", file=sys.stderr)
    family = [tuple(args.contrast)] if args.contrast else list(PRIMARY)
    needed = sorted({m for pair in family for m in pair})
    short = [m for m in needed if len(counts.get(m, {})) < 2]
    if short or any("two jobs" in p for p in problems):
        have = {m: sorted(counts.get(m, {})) for m in needed}
        print(f"error: each method of the family needs 2+ seeds with one job each; seeds found: {have}",
              file=sys.stderr)
        return 2
    success = {m: {s: 100.0 * k / n for s, (k, n) in seeds.items()} for m, seeds in counts.items()}

    methods = [m for m in (*needed, *SECONDARY_ARMS) if m in success]
    print("full-task success per seed (%):")
    print(f"{'seed':>4}  " + "  ".join(f"{m:>10}" for m in methods))
    for seed in sorted({s for m in methods for s in success[m]}):
        print(f"{seed:>4}  " + "  ".join(f"{success[m][seed]:>10.1f}" if seed in success[m] else f"{'—':>10}"
                                      for m in methods))

    report: dict = {"per_seed": {m: {str(s): list(c) for s, c in sorted(counts[m].items())} for m in methods},
                    "margin": args.margin, "primary": [], "secondary": []}
    print(f"\nprimary family ({len(family)} contrast(s), exact sign-flip over seeds, Holm over the family):")
    rows = primary_family(success, family, margin=args.margin)
    for row in rows:
        c = row.contrast
        mdd = ""
        if row.decision == "not resolved":
            mdd = (f"; detectable at 80 % power: {row.minimum_detectable:.1f} points" if row.minimum_detectable
                   is not None else "; no difference up to 100 points is detectable at 80 % power with these seeds")
        print(f"  {row.name}: {c.mean:+.1f} points over {len(c.seeds)} seeds, 95 % CI {fmt_ci(c.ci95)}, "
              f"90 % CI {fmt_ci(c.ci90)}, p = {c.p_sign_flip:.4f}, Holm p = {row.p_holm:.4f}: "
              f"{row.decision}{mdd}")
        entry = row.as_dict()
        entry["cmh"] = cmh_for(counts, row.a, row.b).as_dict()
        report["primary"].append(entry)

    print("\nsecondary (labelled as such; not part of the decision):")
    pairs = list(family)
    for arm in SECONDARY_ARMS:
        if arm in success:
            pairs += [(arm, m) for m in needed if m != arm and set(success[arm]) & set(success[m])]
    for a, b in pairs:
        cmh = cmh_for(counts, a, b)
        odds = "—" if cmh.odds_ratio is None else f"{cmh.odds_ratio:.2f}"
        ci = "" if cmh.ci95 is None else f" [{cmh.ci95[0]:.2f}, {cmh.ci95[1]:.2f}]"
        line = f"  {a} - {b}: CMH over {cmh.strata} seeds p = {cmh.p:.4f}, common odds ratio {odds}{ci}"
        entry = {"a": a, "b": b, "cmh": cmh.as_dict()}
        if (a, b) not in family and len(set(success[a]) & set(success[b])) >= 2:
            c = seed_contrast(success[a], success[b], margin=args.margin)
            line += f"; paired {c.mean:+.1f} points over {len(c.seeds)} seeds, sign-flip p = {c.p_sign_flip:.4f}"
            entry["seed_contrast"] = c.as_dict()
        print(line)
        report["secondary"].append(entry)
    if args.out is not None:
        atomic_write_text(args.out, json.dumps(report, indent=2) + "\n")
        print(f"wrote {args.out}")
    if args.plot is not None:
        atomic_write_bytes(args.plot, render_contrast_plot(rows, args.margin))
        print(f"wrote {args.plot}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
