"""The study plan's power analysis: how many training seeds detect a 10-point difference, or show
equivalence within ±10 points, given the spread the calibration measured.

    python scripts/power_analysis.py docs/results/calibration/runs [--trials 72] [--out power.json]

Finds every archived job under the dir (the table app's discovery; a calibration's flat run dirs
or a study's seed folders), groups the trained runs of one method whose overrides differ only in
``seed=`` and that were scored on ``--trials`` trials, pools their
between-seed variance of full-task success and takes the binomial part out
(``dabi_exp.study.power.seed_sd_from_pairs``). Then, for the seed SD estimate and its one-sided
80 % upper bound, at success levels of 30, 50 and 80 %, it simulates studies (2000 each) and prints
the fewest seeds that give 80 % power for:

- **detect**: a true 10-point difference gives an exact sign-flip p below 0.05/3 (the smallest of a
  Holm family of 3 contrasts must clear this) and below 0.05 (the largest);
- **equivalence**: a true difference of 0 gives a 90 % t-interval inside ±10 points.

Writes the same as JSON (atomically) with ``--out``. Exit 2 when no setting has 2 seeds.
"""

from __future__ import annotations

import argparse
import json
import sys
from dataclasses import asdict
from pathlib import Path

import yaml

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "scripts"))

from calibration_summary import COMMON

from dabi_exp.formats.results import result_stages
from dabi_exp.report.discovery import find_runs
from dabi_exp.study.power import Design, seed_sd_from_pairs, seeds_needed
from dabi_exp.util.atomic_io import atomic_write_text

EFFECT = 10.0  # points: the difference the study must detect, and its equivalence margin
FAMILY = 3     # primary contrasts per protocol (Holm)
LEVELS = (30.0, 50.0, 80.0)


def _setting(run) -> str:
    """The method and the run's overrides but its seed (and those every calibration run shares)."""
    path = run.job_dir / ".hydra" / "overrides.yaml"
    over = yaml.safe_load(path.read_text()) if path.is_file() else []
    return " ".join([run.method] + [o for o in over if not o.startswith(COMMON + ("seed=",))])


def seed_groups(runs_dir: Path, trials: int) -> dict[str, list[tuple[str, float, int]]]:
    """setting -> [(job dir name, full-task %, trials)] for the trained runs scored on ``trials``."""
    runs, _problems = find_runs([runs_dir])
    groups: dict[str, list[tuple[str, float, int]]] = {}
    for run in runs:
        results = [t for o in run.data["objects"] for t in o["trials"]]
        if len(results) != trials or run.method == "replay":
            continue
        last = result_stages(run.data, where=str(run.path))[-1]
        full = 100.0 * sum(bool(t["stages"][last]) for t in results) / len(results)
        groups.setdefault(_setting(run), []).append((run.job_dir.name, full, len(results)))
    return {k: v for k, v in groups.items() if len(v) >= 2}


def analyse(runs_dir: Path, trials: int, n_sims: int = 2000) -> dict:
    groups = seed_groups(runs_dir, trials)
    if not groups:
        raise ValueError(f"error: no setting under {runs_dir} has 2 or more seeds at {trials} trials")
    spread = seed_sd_from_pairs([[(s, n) for _, s, n in g] for g in groups.values()])
    answers = []
    for label, sd in (("estimate", spread.seed_sd), ("upper80", spread.seed_sd_upper80)):
        for base in LEVELS:
            row = {"seed_sd_from": label, "seed_sd": sd, "base": base}
            for name, alpha, kind in (("detect_holm_smallest", 0.05 / FAMILY, "detect"),
                                      ("detect_holm_largest", 0.05, "detect"),
                                      ("equivalence", 0.05, "equivalence")):
                design = Design(seed_sd=sd, base=base, trials=trials, alpha=alpha, margin=EFFECT)
                n, _tried = seeds_needed(EFFECT if kind == "detect" else 0.0, design, kind=kind,
                                         n_sims=n_sims)
                row[name] = n
            answers.append(row)
    return {"trials": trials, "effect": EFFECT, "family": FAMILY, "power_target": 0.8,
            "n_sims": n_sims,
            "groups": {k: [{"run": r, "full_task": s} for r, s, _ in v] for k, v in groups.items()},
            "spread": asdict(spread), "seeds_needed": answers}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("runs", type=Path)
    ap.add_argument("--trials", type=int, default=72, help="trials per job of the runs to pool")
    ap.add_argument("--sims", type=int, default=2000, help="simulated studies per power figure")
    ap.add_argument("--out", type=Path, default=None, help="JSON to write (default: none)")
    args = ap.parse_args(argv)
    if not args.runs.is_dir():
        print(f"error: {args.runs} is not a directory of calibration runs", file=sys.stderr)
        return 2
    try:
        result = analyse(args.runs, args.trials, args.sims)
    except ValueError as e:
        print(e, file=sys.stderr)
        return 2
    sp = result["spread"]
    print(f"{sp['settings']} settings at {args.trials} trials, {sp['dof']} dof: between-seed SD of "
          f"full-task success {sp['observed_sd']:.1f} points observed, {sp['binomial_sd']:.1f} of it "
          f"binomial -> seed SD {sp['seed_sd']:.1f} (80 % upper bound {sp['seed_sd_upper80']:.1f})")
    print(f"seeds for 80 % power ({args.sims} simulated studies each; None: more than the exact "
          f"test's 32):")
    print("| seed SD | success level | detect 10 pts, p < 0.05/3 | detect, p < 0.05 | equivalent within ±10 |")
    print("|---|---:|---:|---:|---:|")
    for r in result["seeds_needed"]:
        print(f"| {r['seed_sd']:.1f} ({r['seed_sd_from']}) | {r['base']:.0f} % | "
              f"{r['detect_holm_smallest']} | {r['detect_holm_largest']} | {r['equivalence']} |")
    if args.out:
        atomic_write_text(args.out, json.dumps(result, indent=2) + "\n")
        print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
