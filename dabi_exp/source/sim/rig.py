"""The sim rig both the demo recorder (Teleop) and the rollout env (PutInDrawerEnv) stand on:
one pybullet scene with the controller parameters, stage thresholds and camera timing of a source
config, the home pose, and where a seed puts the object and the cabinet (so a demo and a rollout
with one seed agree; see ``placement``)."""

from __future__ import annotations

import math

import numpy as np

from .camera_timing import CameraTiming
from .config import as_cfg, check_source_cfg
from .control import ControlParams
from .operator import ik_down
from .placement import Placement, draw_placement, u64  # noqa: F401 (u64 re-exported)
from .scene import Scene
from .stages import StageThresholds

HOME_XYZ = (0.14, 0.0, 0.12)  # tool point at the start of every demo / rollout
HOME_GRIP = -0.008


def home_channels() -> np.ndarray:
    return np.append(ik_down(HOME_XYZ), HOME_GRIP)


def object_placement(scene_cfg, seed: int) -> tuple[tuple[float, float], float]:
    """Object (x, y) and yaw for ``seed`` (see :func:`placement.draw_placement`)."""
    pl = draw_placement(scene_cfg, seed)
    return pl.object_xy, pl.object_yaw


class SimRig:
    def __init__(self, source_cfg):
        source_cfg = as_cfg(source_cfg)
        check_source_cfg(source_cfg)
        self.cfg = source_cfg
        self.dt = 1.0 / float(source_cfg.robot_hz)
        self.ratio = int(round(float(source_cfg.robot_hz) / float(source_cfg.camera_hz)))  # ticks per frame
        self.params = ControlParams.from_cfg(source_cfg.control, source_cfg.robot_hz)
        self.thresholds = StageThresholds.from_cfg(source_cfg.stages)
        self.camera_timing = CameraTiming.from_cfg(source_cfg.get("camera"), source_cfg.robot_hz,
                                                   source_cfg.camera_hz)
        self.scene = Scene(source_cfg.scene, self.dt, (source_cfg.image.height, source_cfg.image.width))

    def place_object(self, object_name: str, seed: int, start=None,
                     range_scale: float = 1.0) -> tuple[Placement, np.ndarray]:
        """Rebuild the world with ``object_name`` and the cabinet where ``seed`` puts them
        (jitter ranges times ``range_scale``) and the arm at ``start`` (5 channels; None = the
        home pose). Returns (placement, start channels)."""
        pl = draw_placement(self.cfg.scene, seed, range_scale)
        th0 = home_channels() if start is None else np.asarray(start, dtype=float)
        self.scene.build(object_name, pl.object_xy, pl.object_yaw, th0, pl.cabinet_xy)
        return pl, th0

    def frame_aligned_ticks(self, duration: float) -> int:
        """Control ticks of a run of at most ``duration`` s that starts and ends on a camera frame
        (tick 0 and every ``ratio``-th tick are frames)."""
        return int(math.floor(duration / self.dt / self.ratio)) * self.ratio + 1

    def close(self) -> None:
        self.scene.close()
