"""How precisely must the arm arrive for the grasp to work? Each training demo is replayed open
loop (the evaluator's blind replay, no cameras) with the object moved a set distance from the spot
it was recorded at, in several directions, and Pick / full-task success is printed per distance.

    OMP_NUM_THREADS=1 python benchmarks/grasp_tolerance.py [--offsets-cm 0 0.5 1 1.5 2] [--directions 4]
        [--demos-per-object 2] [--overrides experiment=calibrate_see ...] [--out FILE.json]

At 0 cm the replay puts the object exactly where the demo found it, so that row is what a policy
that reproduced its demo perfectly would get; the distance where Pick falls to half is the
tolerance a policy's arrival error (the probe's grasp fit) has to stay inside. The cabinet stays
where the demo had it. The demos are the experiment's own recordings (recorded once, cached).
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

DEFAULT_OVERRIDES = ["experiment=calibrate_see", "source.scene.gripper_cam_mount=[0.07,0.0,0.03]",
                     "source.scene.gripper_cam_tilt_deg=20.0"]


def compose(overrides: list[str]):
    from hydra import compose as hydra_compose, initialize_config_dir
    from hydra.core.global_hydra import GlobalHydra

    from dabi_exp.util.config_dir import CONF_DIR

    GlobalHydra.instance().clear()
    with initialize_config_dir(str(CONF_DIR), version_base=None):
        return hydra_compose("config", overrides=overrides)


def shifted_placement(meta: dict, offset_m: float, angle: float):
    """The demo's recorded placement with the object moved ``offset_m`` towards ``angle``."""
    from dabi_exp.tasks.put_in_drawer.placement import Placement

    x, y = (float(v) for v in meta["object_xy"][:2])
    return Placement((x + offset_m * math.cos(angle), y + offset_m * math.sin(angle)),
                     float(meta["object_yaw"]), tuple(float(v) for v in meta["cabinet_xy"][:2]))


def replay_at(env, episode, placement, max_steps: int, stall_steps: int | None, stages) -> dict:
    """One blind replay of ``episode`` with the world built at ``placement``."""
    from dabi_exp.evaluation.replay import ReplayPolicy, _frames
    from dabi_exp.evaluation.rollout import run_trial
    from dabi_exp.tasks.put_in_drawer.rig import home_channels

    def place_object(object_name, seed, start=None, range_scale=1.0):
        th0 = home_channels() if start is None else np.asarray(start, dtype=float)
        env.scene.build(object_name, placement.object_xy, placement.object_yaw, th0, placement.cabinet_xy)
        return placement, th0

    env.place_object = place_object  # this env only: the evaluator's reset, at our placement
    ratio = int(getattr(env, "ratio", 0) or round(len(episode.leader) / max(1, _frames(episode))))
    policy = ReplayPolicy(episode, ratio)
    stall = None if stall_steps is None else max(stall_steps, len(policy.actions))
    outcome = run_trial(env, policy, None, str(episode.meta["object"]), int(episode.meta["seed"]),
                        max_steps, stall, stage_order=stages)
    return outcome.as_json()["stages"]


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--offsets-cm", type=float, nargs="+", default=[0.0, 0.5, 1.0, 1.5, 2.0])
    ap.add_argument("--directions", type=int, default=4, help="directions per offset, evenly spaced")
    ap.add_argument("--demos-per-object", type=int, default=2)
    ap.add_argument("--overrides", nargs="*", default=DEFAULT_OVERRIDES)
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--cache", type=Path, default=ROOT / "outputs" / "cache",
                    help="recordings cache (the app's cache_dir; recorded there if missing)")
    ap.add_argument("--out", type=Path, default=None, help="also write the figures as JSON")
    args = ap.parse_args(argv)
    if args.directions < 1 or args.demos_per_object < 1 or any(o < 0 for o in args.offsets_cm):
        ap.error("--directions and --demos-per-object must be >= 1 and --offsets-cm >= 0")

    import torch

    torch.set_num_threads(args.threads)
    from dabi_exp.evaluation.evaluator import make_eval_env
    from dabi_exp.formats.recording import load_dataset
    from dabi_exp.source.prepare import prepare_recordings
    from dabi_exp.tasks.seam import Task

    cfg = compose(list(args.overrides) + [f"cache_dir={args.cache}"])
    task = Task.from_cfg(cfg.task)
    root = prepare_recordings(cfg.source, cfg.cache_dir, task=task)
    episodes = load_dataset(root, progress=False)
    by_object: dict[str, list] = {}
    for ep in episodes:
        by_object.setdefault(str(ep.meta["object"]), []).append(ep)
    demos = [ep for eps in by_object.values() for ep in eps[: args.demos_per_object]]
    env = make_eval_env(task, cfg.source, cfg.eval)
    env.render = False  # nothing looks: no cameras
    camera_hz = float(env.camera_hz)
    max_steps = int(round(float(cfg.eval.max_seconds) * camera_hz))
    stall_steps = int(round(float(cfg.eval.stall_seconds) * camera_hz)) if cfg.eval.get("stall_seconds") else None
    pick, last = "pick", task.stages[-1]
    print(f"grasp tolerance: {len(demos)} demos ({args.demos_per_object} per object of {sorted(by_object)}), "
          f"replayed open loop with the object moved; {args.directions} directions per offset; {root}")
    print(f"{'offset cm':>9}  {'trials':>6}  {'Pick %':>6}  {'full task %':>11}")
    rows = []
    t0 = time.perf_counter()
    try:
        for off in args.offsets_cm:
            angles = [0.0] if off == 0 else [2 * math.pi * k / args.directions for k in range(args.directions)]
            flags = [replay_at(env, ep, shifted_placement(ep.meta, off / 100.0, a), max_steps, stall_steps,
                               task.stages) for ep in demos for a in angles]
            row = {"offset_cm": off, "trials": len(flags),
                   "pick_pct": 100.0 * sum(f[pick] for f in flags) / len(flags),
                   "full_pct": 100.0 * sum(f[last] for f in flags) / len(flags)}
            rows.append(row)
            print(f"{off:>9.2f}  {row['trials']:>6}  {row['pick_pct']:>6.1f}  {row['full_pct']:>11.1f}", flush=True)
    finally:
        env.close()
    print(f"{time.perf_counter() - t0:.0f} s, {args.threads} torch thread(s)")
    if args.out is not None:
        from dabi_exp.util.atomic_io import atomic_write_text

        atomic_write_text(args.out, json.dumps({"overrides": list(args.overrides), "recordings": str(root),
                                                "demos": len(demos), "rows": rows}, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
