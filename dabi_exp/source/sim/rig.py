"""The bilateral rig every sim task's demo recorder and rollout env stand on: a source config's
controller parameters, camera clock and control step, the task's stage thresholds and its scene
(an :class:`~dabi_exp.source.sim.arm_scene.ArmScene`), and the frame-aligned tick count."""

from __future__ import annotations

import math

from .camera_timing import CameraTiming
from .control import ControlParams


class BilateralRig:
    """``cfg`` is a checked source config (the task checks it first); ``thresholds`` the task's
    stage thresholds; ``scene_class(cfg.scene, dt, (height, width))`` builds its world."""

    def __init__(self, cfg, thresholds, scene_class):
        self.cfg = cfg
        self.dt = 1.0 / float(cfg.robot_hz)
        self.ratio = int(round(float(cfg.robot_hz) / float(cfg.camera_hz)))  # control ticks per camera frame
        self.params = ControlParams.from_cfg(cfg.control, cfg.robot_hz)
        self.thresholds = thresholds
        self.camera_timing = CameraTiming.from_cfg(cfg.get("camera"), cfg.robot_hz, cfg.camera_hz)
        self.scene = scene_class(cfg.scene, self.dt, (int(cfg.image.height), int(cfg.image.width)))

    def frame_aligned_ticks(self, duration: float) -> int:
        """Control ticks of a run of at most ``duration`` s that starts and ends on a camera frame
        (tick 0 and every ``ratio``-th tick are frames)."""
        return int(math.floor(duration / self.dt / self.ratio)) * self.ratio + 1

    def close(self) -> None:
        self.scene.close()
