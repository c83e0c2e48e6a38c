"""How well the wipe task's scripted operator does its own task, on the demo seeds the recorder
would use (first attempts only, so failures are counted, not retried): the share of demos that
reach every stage, the share of the patch wiped, and the normal force held while the eraser is
on the table (median, 5th-95th percentile, share of contact time inside the band).

    python benchmarks/wipe_operator_success.py                      # source=sim_wipe: 5 patches x 8 demos
    python benchmarks/wipe_operator_success.py --demos 2 --out check.json

Rendering is skipped (it does not change the physics), so 40 demos take a few minutes of one core.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np
from omegaconf import OmegaConf

from dabi_exp.source.sim.demos import demo_seed
from dabi_exp.tasks.wipe.patches import PATCHES
from dabi_exp.tasks.wipe.recorder import WipeTeleop
from dabi_exp.tasks.wipe.stages import STAGES
from dabi_exp.util.atomic_io import atomic_write_text
from dabi_exp.util.config_dir import CONF_DIR


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--source", default=str(CONF_DIR / "source" / "sim_wipe.yaml"), help="source config YAML")
    ap.add_argument("--demos", type=int, default=None, help="demos per patch (default: source.demos_per_object)")
    ap.add_argument("--out", type=Path, default=None, help="write the per-demo figures here (JSON)")
    args = ap.parse_args(argv)
    cfg = OmegaConf.load(args.source)
    n = int(args.demos or cfg.demos_per_object)
    rig = WipeTeleop(cfg)
    rows, t0 = [], time.perf_counter()
    try:
        for name in cfg.objects:
            for di in range(n):
                seed = demo_seed(cfg.seed, list(PATCHES).index(name), di, 0)
                episode, flags = rig.run(str(name), seed, render=False)
                m = episode.meta
                rows.append({"patch": str(name), "demo": di, "seed": seed, "stages": flags,
                             **{k: m[k] for k in ("wiped_share", "force_median_n", "force_p05_p95_n",
                                                  "force_in_band_share", "operator_force_n", "duration_s",
                                                  "force_ratio")}})
                print(f"{name:12s} #{di} seed {seed:10d}: {'clean' if flags['clean'] else 'NOT clean':9s} "
                      f"wiped {m['wiped_share']:5.1%}  force median {m['force_median_n']:.2f} N "
                      f"(p5-p95 {m['force_p05_p95_n'][0]:.2f}-{m['force_p05_p95_n'][1]:.2f}), "
                      f"in band {m['force_in_band_share']:5.1%}", flush=True)
    finally:
        rig.close()
    done = {s: float(np.mean([r["stages"][s] for r in rows])) for s in STAGES}
    band = (float(cfg.scene.force_min), float(cfg.scene.force_max))
    summary = {
        "demos": len(rows), "stage_success": done,
        "all_stages": float(np.mean([all(r["stages"].values()) for r in rows])),
        "wiped_share_min": float(min(r["wiped_share"] for r in rows)),
        "force_band_n": list(band),
        "force_median_n": float(np.median([r["force_median_n"] for r in rows])),
        "force_in_band_share_mean": float(np.mean([r["force_in_band_share"] for r in rows])),
        "wall_seconds": round(time.perf_counter() - t0, 1),
    }
    print(f"\n{len(rows)} demos: every stage in {summary['all_stages']:.1%}; per stage "
          + ", ".join(f"{s} {v:.1%}" for s, v in done.items())
          + f"\nforce while on the table: median of demo medians {summary['force_median_n']:.2f} N, "
          f"{summary['force_in_band_share_mean']:.1%} of contact time inside the {band[0]:g}-{band[1]:g} N band; "
          f"least wiped {summary['wiped_share_min']:.1%}; {summary['wall_seconds']:.0f} s")
    if args.out:
        atomic_write_text(args.out, json.dumps({"summary": summary, "demos": rows}, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
