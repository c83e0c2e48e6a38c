"""The sim rig both the demo recorder (Teleop) and the rollout env (PutInDrawerEnv) stand on:
one pybullet scene with the controller parameters and stage thresholds of a source config, the
home pose, and where a seed puts the object (so a demo and a rollout with one seed agree)."""

from __future__ import annotations

import math

import numpy as np

from .config import as_cfg, check_source_cfg
from .control import ControlParams
from .operator import ik_down
from .scene import Scene
from .stages import StageThresholds

HOME_XYZ = (0.14, 0.0, 0.12)  # tool point at the start of every demo / rollout
HOME_GRIP = -0.008


def u64(seed: int) -> int:
    """Any int seed (negative too) as a SeedSequence-friendly non-negative int."""
    return int(seed) & 0xFFFFFFFFFFFFFFFF


def home_channels() -> np.ndarray:
    return np.append(ik_down(HOME_XYZ), HOME_GRIP)


def object_placement(scene_cfg, seed: int) -> tuple[tuple[float, float], float]:
    """Object (x, y) and yaw for ``seed``: nominal position + uniform jitter (its own stream, so
    demos and evaluation rollouts with one seed put the object in the same place)."""
    rng = np.random.default_rng([u64(seed), 7])
    j = float(scene_cfg.object_jitter)
    x0, y0 = (float(v) for v in scene_cfg.object_xy)
    dx, dy = rng.uniform(-j, j, 2)
    yaw = float(rng.uniform(-1, 1) * float(scene_cfg.yaw_jitter))
    return (x0 + float(dx), y0 + float(dy)), yaw


class SimRig:
    def __init__(self, source_cfg):
        source_cfg = as_cfg(source_cfg)
        check_source_cfg(source_cfg)
        self.cfg = source_cfg
        self.dt = 1.0 / float(source_cfg.robot_hz)
        self.ratio = int(round(float(source_cfg.robot_hz) / float(source_cfg.camera_hz)))  # ticks per frame
        self.params = ControlParams.from_cfg(source_cfg.control, source_cfg.robot_hz)
        self.thresholds = StageThresholds.from_cfg(source_cfg.stages)
        self.scene = Scene(source_cfg.scene, self.dt, (source_cfg.image.height, source_cfg.image.width))

    def place_object(self, object_name: str, seed: int, start=None):
        """Rebuild the world with ``object_name`` where ``seed`` puts it and the arm at ``start``
        (5 channels; None = the home pose). Returns (object xy, yaw, start channels)."""
        xy, yaw = object_placement(self.cfg.scene, seed)
        th0 = home_channels() if start is None else np.asarray(start, dtype=float)
        self.scene.build(object_name, xy, yaw, th0)
        return xy, yaw, th0

    def frame_aligned_ticks(self, duration: float) -> int:
        """Control ticks of a run of at most ``duration`` s that starts and ends on a camera frame
        (tick 0 and every ``ratio``-th tick are frames)."""
        return int(math.floor(duration / self.dt / self.ratio)) * self.ratio + 1

    def close(self) -> None:
        self.scene.close()
