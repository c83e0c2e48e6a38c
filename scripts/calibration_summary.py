"""Print one row per calibration run and evaluated checkpoint: its overrides, the optimizer steps,
and per-stage success on the evaluation set (the cumulative stages of Table II, pooled over the
run's trials). A run evaluated at earlier step counts too (``eval.curve_steps``) gets a row per
step count, named ``run@steps``.

    python scripts/calibration_summary.py docs/results/calibration/runs

Each run dir holds ``eval/results.json`` and ``.hydra/overrides.yaml`` (as archived by
``dabi_exp.study.archive``); the table app would pool runs of one method and seed, which is not
what a calibration compares, so each run is its own row here.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import yaml

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from dabi_exp.formats.results import RESULTS_RELPATH, load_results, result_stages  # noqa: E402

# overrides every calibration run shares, left out of the printed row
COMMON = ("experiment=", "eval.envs=", "threads=", "eval.curve_steps=", "hydra.")


def _steps(suffix: str) -> int:
    return int(suffix[1:]) if suffix[1:].isdigit() else 0


def rows(runs: Path) -> list[dict]:
    out = []
    found = [(res, res.parent.parent, "") for res in runs.glob(f"*/{RESULTS_RELPATH.as_posix()}")]
    found += [(res, res.parents[2], "@" + res.parent.name.removeprefix("step_"))
              for res in runs.glob("*/eval/step_*/results.json")]
    for res, job, suffix in sorted(found, key=lambda f: (f[1].name, f[2] != "", _steps(f[2]))):
        data = load_results(res)
        stages = result_stages(data, where=str(res))
        trials = [t for o in data["objects"] for t in o["trials"]]
        over = yaml.safe_load((job / ".hydra" / "overrides.yaml").read_text()) \
            if (job / ".hydra" / "overrides.yaml").is_file() else []
        out.append({"run": job.name + suffix, "method": data["method"], "steps": data.get("steps"),
                    "trials": len(trials),
                    "success": {s: 100.0 * sum(bool(t["stages"][s]) for t in trials) / max(len(trials), 1)
                                for s in stages},
                    "overrides": [o for o in over if not o.startswith(COMMON)]})
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("runs", type=Path)
    args = ap.parse_args(argv)
    found = rows(args.runs)
    if not found:
        print(f"error: no */eval/results.json under {args.runs}", file=sys.stderr)
        return 2
    stages = list(found[0]["success"])
    print("| run | method | steps | trials | " + " | ".join(s.capitalize() for s in stages) +
          " | overrides |")
    print("|---|---|---:|---:|" + "---:|" * len(stages) + "---|")
    for r in found:
        print(f"| {r['run']} | {r['method']} | {r['steps'] or '—'} | {r['trials']} | " +
              " | ".join(f"{r['success'][s]:.1f}" for s in stages) + " | " + " ".join(r["overrides"]) + " |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
