"""Rollout env of the wipe task (``task.env``): the policy's predicted leader (θ, ω, τ) replaces
the leader in the follower's four-channel controller, as in Put-in-Drawer's env; the patch, the
eraser's force and the marks are this task's."""

from __future__ import annotations

from dabi_exp.source.sim.bilateral_loop import FollowerRollout, Observation
from dabi_exp.source.sim.task_env import SimTaskEnv

from .patches import check_patch_names
from .rig import WipeRig, in_demo_range
from .scene import CAMERA_NAMES
from .stages import StageTracker


class WipeEnv(WipeRig, SimTaskEnv):
    """``reset(patch, seed)`` then ``step(leader_ref)`` once per camera period. Deterministic in
    the seed: the world is rebuilt on every reset and the patch and camera timing come from
    ``seed`` only. ``placement_range`` widens the patch's jitter; ``render=False`` (blind
    replay) renders nothing."""

    placement_in_range = staticmethod(in_demo_range)

    def __init__(self, source_cfg, placement_range: float = 1.0, render: bool = True):
        super().__init__(source_cfg)
        self.init_rollout(placement_range, render)
        self.patch_name: str | None = None

    def reset(self, object_name: str, seed: int) -> Observation:
        check_patch_names([object_name], "WipeEnv.reset")
        pl, _ = self.place_patch(object_name, seed, range_scale=self.placement_range)
        self.patch_name, self.placement = object_name, pl
        self._follower = FollowerRollout(self, seed, CAMERA_NAMES, self.render)
        self.tracker = StageTracker(self.thresholds, self.scene.force_band)
        self.stages = self.tracker.observe(self.scene.snapshot(), 0.0)
        return self._follower.observation()

    def step(self, leader_ref) -> tuple[Observation, dict[str, bool]]:
        if self.patch_name is None:
            raise RuntimeError("WipeEnv.step called before reset")
        f = self._follower
        f.step(leader_ref, self.joint_limits, "WipeEnv.step", after_step=self.scene.wipe)
        self.stages = self.tracker.observe(self.scene.snapshot(), f.t)
        return f.observation(), dict(self.stages)
