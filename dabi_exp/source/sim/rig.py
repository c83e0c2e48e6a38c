"""The sim rig both the demo recorder (Teleop) and the rollout env (PutInDrawerEnv) stand on:
one pybullet scene with the controller parameters and stage thresholds of a source config."""

from __future__ import annotations

from .camera_timing import CameraTiming
from .config import as_cfg, check_source_cfg
from .control import ControlParams
from .scene import Scene
from .stages import StageThresholds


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

    def close(self) -> None:
        self.scene.close()
