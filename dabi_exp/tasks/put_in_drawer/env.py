"""Rollout environment for trained policies (Bi-ACT style): the policy's predicted leader
(θ, ω, τ) replaces the leader in the follower's four-channel controller."""

from __future__ import annotations

import numpy as np

from dabi_exp.source.sim.bilateral_loop import FollowerRollout, Observation
from dabi_exp.source.sim.task_env import SimTaskEnv

from .miss_log import MissLog
from .placement import in_demo_range
from .rig import SimRig
from .scene import CAMERA_NAMES
from .stages import empty_stages, update_stages


class PutInDrawerEnv(SimRig, SimTaskEnv):
    """``reset(object_name, seed)`` then ``step(leader_ref)`` once per camera period.

    Deterministic: the world is rebuilt on every reset, the placement (object, cabinet) and the
    camera timing draws come from ``seed`` only (with ``placement_range`` 1, the placement of a
    demo recorded with that seed), so equal seeds and equal references give equal observations.

    Cameras behave as in the recordings (``source.camera``): the observation holds the latest
    frame whose timestamp has passed (it shows the scene ``latency_s`` before its timestamp), and
    the follower state at the query tick. ``placement_range`` widens the placement jitter ranges
    (evaluation puts some placements outside the demos' range); ``render=False`` gives no images
    (blind replay).
    """

    placement_in_range = staticmethod(in_demo_range)

    # a TaskEnv: built with source_cfg= (and the evaluation's placement_range=) by the task
    def __init__(self, source_cfg, placement_range: float = 1.0, render: bool = True):
        super().__init__(source_cfg)
        self.init_rollout(placement_range, render)
        # eval.follower_force: false tracks the predicted position only (a diagnostic)
        self.force_channel = True
        self._miss_log: MissLog | None = None
        self.stages = empty_stages()
        self.object_name: str | None = None

    # -- API -------------------------------------------------------------------------------------
    def reset(self, object_name: str, seed: int) -> Observation:
        from .objects import check_object_names

        check_object_names([object_name], "PutInDrawerEnv.reset")
        pl, _ = self.place_object(object_name, seed, range_scale=self.placement_range)
        self.object_name, self.placement = object_name, pl
        self._follower = FollowerRollout(self, seed, CAMERA_NAMES, self.render)
        self.stages = update_stages(empty_stages(), self.scene.snapshot(), self.thresholds)
        self._miss_log = MissLog(self.scene, self.cfg.operator, self.camera_hz, pl.object_xy)
        return self._follower.observation()

    def step(self, leader_ref) -> tuple[Observation, dict[str, bool]]:
        """Run ``ratio`` control ticks with ``leader_ref`` = [θ x5, ω x5, τ x5] held as the leader,
        then return the next observation and the cumulative stage flags."""
        if self.object_name is None:
            raise RuntimeError("PutInDrawerEnv.step called before reset")
        self._follower.step(leader_ref, self.joint_limits, "PutInDrawerEnv.step", force_channel=self.force_channel)
        snap = self.scene.snapshot()
        self.stages = update_stages(self.stages, snap, self.thresholds)
        obs = self._follower.observation()
        self._miss_log.observe(obs.t, snap, obs.state, np.asarray(leader_ref, dtype=float), self.stages["open"])
        return obs, dict(self.stages)

    def trial_diagnostics(self, stages: dict[str, bool]) -> dict | None:
        """The trial's miss log (``results.json``: ``trials[].miss_log``): where it was lost, and why."""
        return self._miss_log.result(stages) if self._miss_log is not None else None
