"""Speed and bilateral-quality figures of the sim source (prints; no assertions).

    OMP_NUM_THREADS=1 nice python benchmarks/sim_speed.py [--object foam_ball] [--seed 0] [--no-large]
    OMP_NUM_THREADS=1 nice python benchmarks/sim_speed.py --variation [--seeds 0,1,2] [--size 48x64]

``--variation`` records the same demos with the scene before placement variation and camera
timing (conf/source/sim_fixed.yaml, bit-identical to the sim before them) and with the default
scene, and prints both recording real-time factors side by side (one process, one thread).
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import pybullet as p
from omegaconf import OmegaConf

from dabi_exp.util.config_dir import CONF_DIR
from dabi_exp.formats.recording import save_episode
from dabi_exp.tasks.put_in_drawer.recorder import to_episode
from dabi_exp.tasks.put_in_drawer.rig import home_channels
from dabi_exp.source.sim.demos import force_ratio, tracking_error
from dabi_exp.tasks.put_in_drawer.teleop import Teleop


def physics_only(cfg, n: int = 5000) -> float:
    rig = Teleop(cfg)
    rig.scene.build("foam_ball", (0.135, 0.145), 0.0, home_channels(), (0.215, 0.0))
    t = time.perf_counter()
    for _ in range(n):
        p.stepSimulation(physicsClientId=rig.scene.client)
    rate = n / (time.perf_counter() - t)
    rig.close()
    return rate


def demo(cfg, obj: str, seed: int, render: bool, save: bool):
    rig = Teleop(cfg)
    t = time.perf_counter()
    r = rig.run(obj, seed, render=render)
    t_run = time.perf_counter() - t
    t_save = 0.0
    if save:
        with tempfile.TemporaryDirectory() as d:
            t = time.perf_counter()
            save_episode(to_episode(r, 0, 0), Path(d) / "episode_0000")
            t_save = time.perf_counter() - t
    rig.close()
    return r, t_run, t_save


def fixed_cfg(cfg):
    fixed = OmegaConf.load(CONF_DIR / "source" / "sim_fixed.yaml")
    fixed.pop("defaults")
    return OmegaConf.merge(cfg, fixed)


def variation(cfg, obj: str, seeds: list[int], size: tuple[int, int]) -> None:
    cfg.image.height, cfg.image.width = size
    print(f"recording {obj} at {size[0]}x{size[1]}, 2 cams @100 Hz, seeds {seeds}: sim s / wall s (incl. png save)")
    print(f"{'seed':>4s}  {'fixed scene (before)':>24s}  {'varied scene + camera timing':>30s}")
    tot = {"before": [0.0, 0.0], "after": [0.0, 0.0]}
    for seed in seeds:
        row = []
        for key, c in (("before", fixed_cfg(cfg)), ("after", cfg)):
            r, t_run, t_save = demo(c, obj, seed, render=True, save=True)
            sim_s = float(r.robot_t[-1])
            tot[key][0] += sim_s
            tot[key][1] += t_run + t_save
            row.append(f"{sim_s:5.1f} s / {t_run + t_save:5.1f} s = {sim_s / (t_run + t_save):.2f}x")
        print(f"{seed:4d}  {row[0]:>24s}  {row[1]:>30s}")
    b, a = (tot[k][0] / tot[k][1] for k in ("before", "after"))
    print(f"real-time factor over all seeds: before {b:.2f}x, after {a:.2f}x (after/before {a / b:.2f})")


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--object", default="foam_ball")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--no-large", action="store_true", help="skip the 240x320 run")
    ap.add_argument("--variation", action="store_true", help="before/after placement variation + camera timing")
    ap.add_argument("--seeds", default="0,1,2")
    ap.add_argument("--size", default="48x64")
    args = ap.parse_args()
    cfg = OmegaConf.load(CONF_DIR / "source" / "sim.yaml")
    if args.variation:
        h, w = (int(v) for v in args.size.split("x"))
        variation(cfg, args.object, [int(s) for s in args.seeds.split(",")], (h, w))
        return
    print(f"physics only (stepSimulation, scene at rest): {physics_only(cfg):,.0f} steps/s")
    r, t_run, _ = demo(cfg, args.object, args.seed, render=False, save=False)
    sim_s = float(r.robot_t[-1])
    n = len(r.robot_t)
    print(f"control + physics, no cameras: {n / t_run:,.0f} ticks/s  ({sim_s / t_run:.2f}x real time)")
    sizes = [(96, 128)] + ([] if args.no_large else [(240, 320)])
    for h, w in sizes:
        cfg.image.height, cfg.image.width = h, w
        r, t_run, t_save = demo(cfg, args.object, args.seed, render=True, save=True)
        print(f"record demo {h}x{w}, 2 cams @100 Hz ({len(r.frame_t)} frames/cam, {sim_s:.1f} s sim): "
              f"run {t_run:.1f} s = {sim_s / t_run:.2f}x real time; +save png {t_save:.1f} s "
              f"-> {sim_s / (t_run + t_save):.2f}x overall")
    print(f"demo {args.object} seed {args.seed}: stages {r.stages}")
    print(f"mean |θ_l − θ_f| over arm joints: {tracking_error(r.leader, r.follower):.2e} rad")
    print(f"force ratio ‖τ_l+τ_f‖/(‖τ_l‖+‖τ_f‖): all 5 channels {force_ratio(r.leader, r.follower):.3f}, "
          f"arm joints only {force_ratio(r.leader, r.follower, slice(0, 4)):.3f}, "
          f"gripper {force_ratio(r.leader, r.follower, slice(4, 5)):.3f}")


if __name__ == "__main__":
    main()
