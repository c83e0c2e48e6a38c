"""How often blind replay could clean a wipe patch, from geometry alone: each evaluation trial's
marks against the eraser's face swept along the replayed demo's planned pressing path (no
physics, no force band, the face taken square to the world axes). It tells in a second whether a
change to the patches or the operator's strokes leaves the task solvable without cameras.

    python benchmarks/wipe_replay_geometry.py [overrides]      # e.g. source.operator.margin=0.012

Pairs trials with demos as the replay does (trial t of a patch: its t-th demo, cycling; an
untrained patch: the t-th demo of all) on experiment=wipe_see's evaluation set.
"""

from __future__ import annotations

import math
import sys

import numpy as np

from dabi_exp.evaluation.placements import trial_seed
from dabi_exp.source.sim.motion import u64
from dabi_exp.source.sim.demos import demo_seed
from dabi_exp.tasks.wipe.operator import WipeOperator
from dabi_exp.tasks.wipe.patches import PATCHES
from dabi_exp.tasks.wipe.rig import HOME_XYZ, draw_patch
from dabi_exp.tasks.wipe.scene import ERASER_HALF, MARK_CELL
from dabi_exp.util.config_dir import compose_config


def mark_centres(name: str, xy, yaw: float) -> np.ndarray:
    nx, ny = (max(1, int(round(s / MARK_CELL))) for s in PATCHES[name].size)
    u = (np.arange(nx) - (nx - 1) / 2) * MARK_CELL
    v = (np.arange(ny) - (ny - 1) / 2) * MARK_CELL
    uu, vv = (g.ravel() for g in np.meshgrid(u, v, indexing="ij"))
    c, s = math.cos(yaw), math.sin(yaw)
    return np.stack([xy[0] + c * uu - s * vv, xy[1] + s * uu + c * vv], axis=1)


def pressing_path(op: WipeOperator, samples: int = 60) -> np.ndarray:
    pts, p0 = [], np.asarray(HOME_XYZ, dtype=float)
    for end, _, pressing in op.segments:
        if pressing:
            pts += [p0 + a * (end - p0) for a in np.linspace(0, 1, samples)]
        p0 = end
    return np.array(pts)[:, :2]


def main(overrides: list[str]) -> float:
    cfg = compose_config(overrides=["experiment=wipe_see", *overrides])
    src = cfg.source
    trained = [n for n in cfg.task.objects if cfg.task.objects[n].trained]
    paths: dict[str, list[np.ndarray]] = {}
    for name in trained:
        for di in range(int(src.demos_per_object)):
            seed = demo_seed(src.seed, list(PATCHES).index(name), di, 0)
            pl = draw_patch(src.scene, seed)
            op = WipeOperator(src.operator, pl.patch_xy, pl.patch_yaw, PATCHES[name].size,
                              np.random.default_rng([u64(seed), 11]), np.ones(5), 1e-3, HOME_XYZ,
                              float(src.operator.grip))
            paths.setdefault(name, []).append(pressing_path(op))
    every = [p for name in trained for p in paths[name]]
    clean = []
    for name in cfg.task.objects:
        for t in range(int(cfg.eval.trials)):
            pl = draw_patch(src.scene, trial_seed(cfg.eval, 0, t, name), float(cfg.eval.placement_range))
            marks = mark_centres(name, pl.patch_xy, pl.patch_yaw)
            path = paths[name][t % len(paths[name])] if name in paths else every[t % len(every)]
            d = marks[:, None, :] - path[None, :, :]
            covered = ((np.abs(d[..., 0]) <= ERASER_HALF[2]) & (np.abs(d[..., 1]) <= ERASER_HALF[1])).any(1)
            clean.append(covered.mean() >= float(src.stages.clean))
    share = float(np.mean(clean))
    print(f"geometric replay clean: {share:.1%} of {len(clean)} trials")
    return share


if __name__ == "__main__":
    main(sys.argv[1:])
