"""Record the wipe demonstrations (``task.sim.recorder``): the scripted operator on the leader,
the follower wiping in pybullet under four-channel bilateral control at the robot rate, both
cameras on the source's camera clock, into the same dataset format as every recording."""

from __future__ import annotations

import logging
from pathlib import Path

import numpy as np
from tqdm import tqdm

from dabi_exp.formats.recording import CameraStream, Episode, save_episode, write_dataset_info
from dabi_exp.source.sim.bilateral_loop import n_frames_due, record_bilateral
from dabi_exp.source.sim.placement import u64
from dabi_exp.source.sim.recorder import SimRecordingError, demo_seed
from dabi_exp.source.sim.teleop import force_ratio, tracking_error

from .operator import WipeOperator
from .patches import PATCHES
from .rig import HOME_XYZ, WipeRig
from .scene import CAMERA_NAMES
from .stages import STAGES, StageTracker

log = logging.getLogger(__name__)


class WipeTeleop(WipeRig):
    """One pybullet client; ``run(patch, seed)`` records one demo and returns it as an Episode
    plus its stage flags."""

    def __init__(self, source_cfg):
        super().__init__(source_cfg)
        self.hand_inertia = 2 * self.params.nominal_inertia / np.maximum(self.params.kf, 0.05)

    def run(self, patch_name: str, seed: int, render: bool = True) -> tuple[Episode, dict[str, bool]]:
        cfg, sc, dt = self.cfg, self.scene, self.dt
        placement, th0 = self.place_patch(patch_name, seed)
        op = WipeOperator(cfg.operator, placement.patch_xy, placement.patch_yaw, PATCHES[patch_name].size,
                          np.random.default_rng([u64(seed), 11]), self.hand_inertia, dt, HOME_XYZ, self.grip)
        n = self.frame_aligned_ticks(op.duration)
        force = np.zeros(n, np.float32)
        tracker = StageTracker(self.thresholds, sc.force_band)

        def log_force(k: int) -> None:
            force[k] = sc.force

        rec = record_bilateral(self, th0, op.hand, n, seed, CAMERA_NAMES, render, on_tick=log_force,
                               on_frame=lambda t: tracker.observe(sc.snapshot(), t), after_step=sc.wipe)
        L, F, schedules, frames = rec.leader, rec.follower, rec.schedules, rec.frames
        flags = tracker.observe(sc.snapshot(), (n - 1) * dt)
        robot_t = np.arange(n, dtype=np.float64) / float(cfg.robot_hz)
        pressed = force > float(self.thresholds.touch_force)
        lo, hi = sc.force_band
        timing = self.camera_timing
        meta = {
            "object": patch_name, "source": "sim", "seed": int(seed), "operator": "scripted wipe",
            "stages": {s: bool(flags[s]) for s in STAGES},
            "torque": "RFOB reaction-torque estimate (N m; gripper N), applied-to-surroundings sign",
            **placement.as_meta(), **op.info,
            "wiped_share": round(sc.wiped_share(), 4),
            "force_in_band_share": round(float(np.mean((force[pressed] >= lo) & (force[pressed] <= hi)))
                                         if pressed.any() else 0.0, 4),
            "force_median_n": round(float(np.median(force[pressed])) if pressed.any() else 0.0, 4),
            "force_p05_p95_n": [round(float(v), 4) for v in (np.percentile(force[pressed], [5, 95])
                                                              if pressed.any() else (0.0, 0.0))],
            "tracking_error_rad": tracking_error(L, F), "force_ratio": force_ratio(L, F),
            "duration_s": float(robot_t[-1]),
            "camera_timing": {"latency_s": timing.latency_s, "jitter_s": timing.jitter_s,
                              "drop_prob": timing.drop_prob,
                              "dropped": {c: int(n_frames_due(n, self.ratio) - len(schedules[c].t))
                                          for c in CAMERA_NAMES}},
        }
        cams = {c: CameraStream(schedules[c].t, frames[c]) for c in CAMERA_NAMES} if render else {}
        return Episode(robot_t, L, F, cams, meta), flags


def record_wipe_dataset(source_cfg, root: Path, progress: bool = True) -> list[Path]:
    """Write ``dataset.yaml`` and ``episode_%04d`` for every patch x demo into ``root``; a demo
    that misses a stage is re-recorded with the next attempt's seed, up to ``source.max_attempts``."""
    rig = WipeTeleop(source_cfg)
    cfg = rig.cfg
    root = Path(root)
    root.mkdir(parents=True, exist_ok=True)
    hz = float(cfg.camera_hz)
    write_dataset_info(root, robot_hz=float(cfg.robot_hz), cameras={c: hz for c in CAMERA_NAMES},
                       task="wipe", source="sim", simulator="pybullet",
                       image={"height": int(cfg.image.height), "width": int(cfg.image.width)})
    patches = list(cfg.objects)
    n_demos = int(cfg.demos_per_object)
    paths: list[Path] = []
    bar = tqdm(total=len(patches) * n_demos, desc="recording wipe demos", disable=not progress, unit="demo")
    try:
        for name in patches:
            index = list(PATCHES).index(name)  # stable whatever `objects` lists
            for di in range(n_demos):
                for attempt in range(int(cfg.max_attempts)):
                    seed = demo_seed(cfg.seed, index, di, attempt)
                    episode, flags = rig.run(name, seed, render=True)
                    if all(flags.values()):
                        break
                    missed = next(s for s in STAGES if not flags[s])
                    log.warning(f"wipe demo {name} #{di} (seed {seed}) missed stage '{missed}' "
                                f"(wiped {episode.meta['wiped_share']:.0%}); discarded, retrying with the next seed")
                else:
                    raise SimRecordingError(
                        f"scripted wipe operator failed {cfg.max_attempts} attempts for patch {name!r} demo {di} "
                        f"(source.seed={cfg.seed}); raise source.max_attempts or check the scene")
                episode.meta.update({"attempt": attempt, "demo_index": di})
                path = root / f"episode_{len(paths):04d}"
                save_episode(episode, path, image_format=str(cfg.get("image_format", "png")))
                paths.append(path)
                bar.update(1)
    finally:
        bar.close()
        rig.close()
    return paths
