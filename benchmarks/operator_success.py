"""Scripted-operator success per object and stage (no cameras), over N seeds.

    OMP_NUM_THREADS=1 nice python benchmarks/operator_success.py [--seeds 10] [--objects foam_ball,...]
        [--fixed | --source sim_study] [--range-scale 1.2]

The operator plans from the true poses (cabinet, drawer, object) of each seed's placement.
``--fixed`` runs the scene before placement variation (conf/source/sim_fixed.yaml), ``--source``
any source choice that extends the sim (e.g. sim_study, the calibrated sim the study runs on);
``--range-scale`` widens the placement jitter ranges as evaluation does (eval.placement_range).
"""

from __future__ import annotations

import argparse
import time

import numpy as np
from omegaconf import OmegaConf

from dabi_exp.util.config_dir import CONF_DIR
from dabi_exp.tasks.put_in_drawer.objects import ALL_OBJECTS, STAGES
from dabi_exp.tasks.put_in_drawer.teleop import Teleop



def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--seeds", type=int, default=10)
    ap.add_argument("--first-seed", type=int, default=0)
    ap.add_argument("--objects", default=",".join(ALL_OBJECTS))
    ap.add_argument("--fixed", action="store_true", help="the scene before placement variation")
    ap.add_argument("--source", default="sim", help="a source choice extending sim.yaml (conf/source/<name>.yaml)")
    ap.add_argument("--range-scale", type=float, default=1.0, help="widen placement jitter ranges")
    args = ap.parse_args()
    cfg = OmegaConf.load(CONF_DIR / "source" / "sim.yaml")
    choice = "sim_fixed" if args.fixed else args.source
    if choice != "sim":
        path = CONF_DIR / "source" / f"{choice}.yaml"
        if not path.is_file():
            ap.error(f"--source {choice}: no {path}")
        variant = OmegaConf.load(path)
        if list(variant.pop("defaults", [])) != ["sim", "_self_"]:
            ap.error(f"--source {choice}: {path} does not extend sim.yaml")
        cfg = OmegaConf.merge(cfg, variant)
    cfg.scene.object_jitter = float(cfg.scene.object_jitter) * args.range_scale
    cfg.scene.cabinet_jitter = float(cfg.scene.cabinet_jitter) * args.range_scale
    print(f"scene: cabinet_jitter ±{cfg.scene.cabinet_jitter:.3f} m, object_jitter ±{cfg.scene.object_jitter:.3f} m, "
          f"operator speed {list(cfg.operator.speed_range)}, pause_prob {cfg.operator.pause_prob}, "
          f"correction_prob {cfg.operator.correction_prob}")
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
