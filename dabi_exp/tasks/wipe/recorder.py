"""Record the wipe demonstrations (``task.sim.recorder``): the scripted operator on the leader,
the follower wiping in pybullet under four-channel bilateral control at the robot rate, both
cameras on the source's camera clock, into the same dataset format as every recording."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from dabi_exp.formats.recording import CameraStream, Episode
from dabi_exp.source.sim.bilateral_loop import record_bilateral
from dabi_exp.source.sim.demos import force_ratio, record_demo_dataset, tracking_error
from dabi_exp.source.sim.motion import u64

from .operator import WipeOperator
from .patches import PATCHES
from .rig import HOME_XYZ, WipeRig
from .scene import CAMERA_NAMES
from .stages import STAGES, StageTracker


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
            "camera_timing": self.camera_timing.meta(n, schedules),
        }
        cams = {c: CameraStream(schedules[c].t, frames[c]) for c in CAMERA_NAMES} if render else {}
        return Episode(robot_t, L, F, cams, meta), flags


def record_wipe_dataset(source_cfg, root: Path, progress: bool = True) -> list[Path]:
    """The wipe task's recorder (``task.sim.recorder``): every patch x demo, as the sim's shared
    :func:`record_demo_dataset` records them (a demo that misses a stage is re-recorded with the
    next attempt's seed, up to ``source.max_attempts``)."""
    rig = WipeTeleop(source_cfg)

    def attempt_demo(name: str, seed: int, demo_index: int, attempt: int):
        episode, flags = rig.run(name, seed, render=True)
        missed = None if all(flags.values()) else \
            f"missed stage '{next(s for s in STAGES if not flags[s])}' (wiped {episode.meta['wiped_share']:.0%})"
        episode.meta.update({"attempt": attempt, "demo_index": demo_index})
        return episode, missed

    return record_demo_dataset(rig, rig.cfg, root, "wipe", PATCHES, attempt_demo, "wipe demo", progress)


record_wipe_dataset.parallel_by_object = True  # built on record_demo_dataset: shares of objects merge exactly
