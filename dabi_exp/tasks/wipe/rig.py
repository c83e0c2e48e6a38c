"""The wipe rig the demo recorder and the rollout env stand on: one :class:`WipeScene` with the
controller, stage thresholds and camera clock of a ``source=sim_wipe`` config, the home pose, and
where a seed puts the patch (so a demo and a rollout with one seed agree)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from dabi_exp.source.sim.config import as_cfg
from dabi_exp.source.sim.motion import ik_down, u64
from dabi_exp.source.sim.rig import BilateralRig

from .patches import check_patch_names
from .scene import WipeScene
from .stages import WipeThresholds

HOME_XYZ = (0.14, 0.0, 0.10)  # tool point at the start of every demo / rollout
PATCH_STREAM = 7  # np.random.default_rng([seed, 7]): the patch; the operator has 11, the cameras 13


@dataclass(frozen=True)
class PatchPlacement:
    patch_xy: tuple[float, float]
    patch_yaw: float

    def as_meta(self) -> dict:
        """What every wipe episode's meta.yaml and every trial record hold (world m, rad)."""
        return {"patch_xy": [float(v) for v in self.patch_xy], "patch_yaw": float(self.patch_yaw)}


def draw_patch(scene_cfg, seed: int, range_scale: float = 1.0) -> PatchPlacement:
    """Nominal centre + uniform jitter (times ``range_scale``), any yaw within ``yaw_jitter``."""
    rng = np.random.default_rng([u64(seed), PATCH_STREAM])
    j = float(scene_cfg.patch_jitter) * float(range_scale)
    dx, dy = rng.uniform(-j, j, 2)
    yaw = float(rng.uniform(-1, 1) * float(scene_cfg.yaw_jitter))
    x0, y0 = (float(v) for v in scene_cfg.patch_xy)
    return PatchPlacement((x0 + float(dx), y0 + float(dy)), yaw)


def in_demo_range(scene_cfg, pl: PatchPlacement, tol: float = 1e-9) -> bool:
    d = np.abs(np.subtract(pl.patch_xy, [float(v) for v in scene_cfg.patch_xy]))
    return bool(np.all(d <= float(scene_cfg.patch_jitter) + tol))


def trial_placement(source_cfg, seed: int, range_scale: float = 1.0) -> dict | None:
    """The wipe task's ``task.sim.placements`` hook: trial ``seed``'s patch, drawn without pybullet."""
    scene = source_cfg.get("scene") if hasattr(source_cfg, "get") else None
    if scene is None or "patch_jitter" not in scene:
        return None
    pl = draw_patch(scene, seed, range_scale)
    return {**pl.as_meta(), "in_demo_range": in_demo_range(scene, pl)}


def check_wipe_cfg(cfg) -> None:
    """ValueError naming the key for anything the wipe sim cannot run with."""
    if cfg.get("kind", "sim") != "sim":
        raise ValueError(f"source.kind must be 'sim' for the wipe simulator, got {cfg.get('kind')!r}")
    check_patch_names(list(cfg.objects), "source.objects")
    if not list(cfg.objects):
        raise ValueError("source.objects is empty")
    for key in ("demos_per_object", "max_attempts"):
        v = cfg[key]
        if int(v) != v or int(v) < 1:
            raise ValueError(f"source.{key} must be a positive integer, got {v!r}")
    ratio = float(cfg.robot_hz) / float(cfg.camera_hz)
    if abs(ratio - round(ratio)) > 1e-9 or round(ratio) < 1:
        raise ValueError(f"source.camera_hz={cfg.camera_hz} must divide source.robot_hz={cfg.robot_hz}")
    sc = cfg.scene
    for key in ("patch_jitter", "yaw_jitter", "force_min", "eraser_mass"):
        if not float(sc[key]) >= 0:
            raise ValueError(f"source.scene.{key} must be >= 0, got {sc[key]!r}")
    if not float(sc.force_min) < float(sc.force_max):
        raise ValueError(f"source.scene.force_min={sc.force_min} must be below force_max={sc.force_max}")
    lo, hi = (float(v) for v in cfg.operator.force_range)
    if not float(sc.force_min) <= lo <= hi <= float(sc.force_max):
        raise ValueError(f"source.operator.force_range={[lo, hi]} must lie inside the band "
                         f"[scene.force_min, scene.force_max]=[{sc.force_min}, {sc.force_max}]")
    if len(list(sc.patch_xy)) != 2:
        raise ValueError(f"source.scene.patch_xy must be [x, y] (m), got {list(sc.patch_xy)}")


def home_channels(grip: float) -> np.ndarray:
    return np.append(ik_down(HOME_XYZ), grip)


class WipeRig(BilateralRig):
    def __init__(self, source_cfg):
        cfg = as_cfg(source_cfg)
        check_wipe_cfg(cfg)
        super().__init__(cfg, WipeThresholds.from_cfg(cfg.stages), WipeScene)
        self.grip = float(cfg.operator.grip)

    def place_patch(self, patch_name: str, seed: int, range_scale: float = 1.0) -> tuple[PatchPlacement, np.ndarray]:
        pl = draw_patch(self.cfg.scene, seed, range_scale)
        th0 = home_channels(self.grip)
        self.scene.build(patch_name, pl.patch_xy, pl.patch_yaw, th0)
        return pl, th0
