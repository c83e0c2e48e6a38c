"""The wipe task's force ablation, analysed as docs/results/wipe/TORQUE_PLAN.md fixed it.

    python scripts/torque_ablation.py docs/results/wipe/runs [--out docs/results/wipe/torque_ablation.json]

Finds every archived job under the given dirs (the table app's discovery), keeps the two arms'
labels (``downsample``: angle + velocity + torque; ``downsample_no_torque``: angle + velocity),
and prints per seed the success of each arm on the primary endpoint (the last stage: the full
task) and the secondary stages, then the paired contrast with torque - without torque: mean, 95 %
t-interval, exact sign-flip p and the plan's decision. Writes the same as JSON (atomically).
Exit 2 when an arm has fewer than 2 seeds, or a seed has two jobs in one arm.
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
from dabi_exp.study.seed_contrast import seed_contrast  # noqa: E402
from dabi_exp.util.atomic_io import atomic_write_text  # noqa: E402

WITH, WITHOUT = "downsample", "downsample_no_torque"
SECONDARY = ("clean", "contact")


def per_seed_success(runs, method: str) -> tuple[dict[int, dict[str, float]], list[str]]:
    """seed -> {stage: % of that job's trials reaching it} for one arm, and the problems found."""
    out: dict[int, dict[str, float]] = {}
    problems = []
    for run in runs:
        if run.method != method:
            continue
        if run.seed in out:
            problems.append(f"{method} seed {run.seed}: two jobs ({run.job_dir}); keep one")
            continue
        trials = [t for o in run.data["objects"] for t in o["trials"]]
        stages = result_stages(run.data, where=str(run.path))
        out[run.seed] = {s: 100.0 * sum(bool(t["stages"][s]) for t in trials) / len(trials)
                         for s in stages}
        out[run.seed]["trials"] = len(trials)
        out[run.seed]["full"] = out[run.seed][stages[-1]]
    return out, problems


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("dirs", nargs="+", type=Path)
    ap.add_argument("--out", type=Path, default=None, help="JSON to write (default: none)")
    args = ap.parse_args(argv)
    runs, problems = find_runs(args.dirs)
    arms = {}
    for method in (WITH, WITHOUT):
        arms[method], more = per_seed_success(runs, method)
        problems += more
    for p in problems:
        print(f"warning: {p}", file=sys.stderr)
    if any(len(v) < 2 for v in arms.values()) or any("two jobs" in p for p in problems):
        print(f"error: each arm needs 2+ seeds with one job each; found "
              f"{WITH}: {sorted(arms[WITH])}, {WITHOUT}: {sorted(arms[WITHOUT])}", file=sys.stderr)
        return 2

    print(f"{'seed':>4}  {'with torque':>12}  {'without':>8}  "
          + "  ".join(f"{s + ' w/wo':>14}" for s in SECONDARY))
    for seed in sorted(set(arms[WITH]) | set(arms[WITHOUT])):
        a, b = arms[WITH].get(seed), arms[WITHOUT].get(seed)
        cell = lambda r, k: f"{r[k]:.1f}" if r else "—"  # noqa: E731
        print(f"{seed:>4}  {cell(a, 'full'):>12}  {cell(b, 'full'):>8}  "
              + "  ".join(f"{cell(a, s) + ' / ' + cell(b, s):>14}" for s in SECONDARY))

    report = {"arms": {WITH: "angle, velocity, torque", WITHOUT: "angle, velocity"},
              "per_seed": {m: {str(s): v for s, v in sorted(arms[m].items())} for m in arms},
              "unpaired_seeds": sorted(set(arms[WITH]) ^ set(arms[WITHOUT]))}
    for endpoint in ("full", *SECONDARY):
        c = seed_contrast({s: v[endpoint] for s, v in arms[WITH].items()},
                          {s: v[endpoint] for s, v in arms[WITHOUT].items()})
        report[endpoint] = c.as_dict()
        label = "primary, full task" if endpoint == "full" else f"secondary, {endpoint}"
        ci = f"[{c.ci95[0]:+.1f}, {c.ci95[1]:+.1f}]"
        print(f"{label}: with - without torque = {c.mean:+.1f} points over {len(c.seeds)} seeds, "
              f"95% t-CI {ci}, sign-flip p = {c.p_sign_flip:.3f}: {c.decision}")
    if report["unpaired_seeds"]:
        print(f"seeds in one arm only (left out of the pairing): {report['unpaired_seeds']}")
    if args.out is not None:
        atomic_write_text(args.out, json.dumps(report, indent=2) + "\n")
        print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
