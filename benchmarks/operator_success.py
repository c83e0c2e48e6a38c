"""Scripted-operator success per object and stage (no cameras), over N seeds.

    nice python benchmarks/operator_success.py [--seeds 10] [--objects foam_ball,...]
"""

from __future__ import annotations

import argparse
import time

import numpy as np
from omegaconf import OmegaConf

from dabi_exp.conf import CONF_DIR
from dabi_exp.objects import ALL_OBJECTS, STAGES
from dabi_exp.source.sim.teleop import Teleop



def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--seeds", type=int, default=10)
    ap.add_argument("--first-seed", type=int, default=0)
    ap.add_argument("--objects", default=",".join(ALL_OBJECTS))
    args = ap.parse_args()
    cfg = OmegaConf.load(CONF_DIR / "source" / "sim.yaml")
    rig = Teleop(cfg)
    print(f"{'object':14s} " + " ".join(f"{s:>5s}" for s in STAGES) + "  total  track_rad  force_ratio  s/demo")
    t_all = time.time()
    for name in args.objects.split(","):
        counts = dict.fromkeys(STAGES, 0)
        track, ratio, fails = [], [], []
        t0 = time.time()
        for seed in range(args.first_seed, args.first_seed + args.seeds):
            r = rig.run(name, seed, render=False)
            for s in STAGES:
                counts[s] += int(r.stages[s])
            if not r.success:
                fails.append((seed, next(s for s in STAGES if not r.stages[s])))
            track.append(r.info["tracking_error_rad"])
            ratio.append(r.info["force_ratio"])
        total = counts["close"]
        print(f"{name:14s} " + " ".join(f"{counts[s]:5d}" for s in STAGES)
              + f"  {total:3d}/{args.seeds}  {np.mean(track):.5f}    {np.mean(ratio):.3f}"
              f"        {(time.time() - t0) / args.seeds:.1f}  fails(seed, first stage missed)={fails}",
              flush=True)
    rig.close()
    print(f"total wall {time.time() - t_all:.0f} s")


if __name__ == "__main__":
    main()
