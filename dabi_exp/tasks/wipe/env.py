"""Rollout env of the wipe task (``task.env``): the policy's predicted leader (θ, ω, τ) replaces
the leader in the follower's four-channel controller, as in Put-in-Drawer's env; the patch, the
eraser's force and the marks are this task's."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from dabi_exp.source.sim.camera_timing import LiveCamera
from dabi_exp.source.sim.control import JointObserver, encoder, follower_ref
from dabi_exp.source.sim.scene import channel_limits
from dabi_exp.tasks.seam import TaskEnv

from .patches import check_patch_names
from .rig import PatchPlacement, WipeRig, in_demo_range
from .scene import CAMERA_NAMES
from .stages import StageTracker


@dataclass
class Observation:
    images: dict[str, np.ndarray]  # camera -> uint8[H, W, 3], the latest frame that has arrived
    state: np.ndarray  # float32[15] follower [angle x5, velocity x5, torque x5]
    t: float
    image_t: dict[str, float] | None = None


class WipeEnv(WipeRig, TaskEnv):
    """``reset(patch, seed)`` then ``step(leader_ref)`` once per camera period. Deterministic in
    the seed: the world is rebuilt on every reset and the patch and camera timing come from
    ``seed`` only. ``placement_range`` widens the patch's jitter; ``render=False`` (blind
    replay) renders nothing."""

    camera_names: tuple[str, ...] = CAMERA_NAMES
    source_kinds = ("sim",)

    @property
    def camera_hz(self) -> float:
        return float(self.cfg.camera_hz)

    def __init__(self, source_cfg, placement_range: float = 1.0, render: bool = True):
        super().__init__(source_cfg)
        if not float(placement_range) > 0:
            raise ValueError(f"eval.placement_range must be positive, got {placement_range}")
        self.placement_range = float(placement_range)
        self.render = bool(render)
        self.joint_limits = channel_limits()
        self.placement: PatchPlacement | None = None
        self.patch_name: str | None = None
        self._cams: dict[str, LiveCamera] = {}
        self._tick = 0

    def placement_record(self) -> dict:
        if self.placement is None:
            raise RuntimeError("WipeEnv.placement_record called before reset")
        return {**self.placement.as_meta(), "in_demo_range": in_demo_range(self.cfg.scene, self.placement)}

    def _sense(self) -> None:
        sc = self.scene
        self._q6, self._v6 = sc.read()
        self._theta = encoder(sc.to_channels(self._q6), self.params.encoder_counts)
        self._obs.update(self._theta, self._cmd, sc.gravity(self._q6))

    def _observation(self) -> Observation:
        k, o = self._tick, self._obs
        images = {c: cam.arrived(k) for c, cam in self._cams.items()}
        image_t = {c: cam.latest_t for c, cam in self._cams.items()}
        state = np.concatenate([self._theta, o.omega, o.tau_res]).astype(np.float32)
        return Observation(images, state, k / float(self.cfg.robot_hz), image_t)

    def reset(self, object_name: str, seed: int) -> Observation:
        check_patch_names([object_name], "WipeEnv.reset")
        pl, _ = self.place_patch(object_name, seed, range_scale=self.placement_range)
        sc = self.scene
        self.patch_name, self.placement = object_name, pl
        self._cams = {c: LiveCamera(self.camera_timing, seed, ci, (lambda c=c: sc.render(c)))
                      for ci, c in enumerate(CAMERA_NAMES)} if self.render else {}
        q6, _ = sc.read()
        grav = sc.gravity(q6)
        self._obs = JointObserver(self.params, encoder(sc.to_channels(q6), self.params.encoder_counts))
        self._obs.reset_bias(grav, grav)
        self._cmd = grav.copy()
        self._tick = 0
        self._sense()
        for cam in self._cams.values():
            cam.tick(0)
        self.tracker = StageTracker(self.thresholds, sc.force_band)
        self.stages = self.tracker.observe(sc.snapshot(), 0.0)
        return self._observation()

    def step(self, leader_ref) -> tuple[Observation, dict[str, bool]]:
        if self.patch_name is None:
            raise RuntimeError("WipeEnv.step called before reset")
        ref = np.asarray(leader_ref, dtype=float).reshape(15)
        if not np.all(np.isfinite(ref)):
            raise ValueError(f"WipeEnv.step: leader_ref has NaN/inf: {ref}")
        lo, hi = self.joint_limits
        lim = self.params.torque_limit
        th_ref, om_ref, tau_ref = np.clip(ref[:5], lo, hi), ref[5:10], np.clip(ref[10:], -lim, lim)
        prm, sc = self.params, self.scene
        for _ in range(self.ratio):
            o = self._obs
            r = follower_ref(prm, th_ref, om_ref, tau_ref, self._theta, o.omega, o.tau_res)
            self._cmd = np.clip(r + o.tau_dis, -lim, lim)
            sc.apply(self._cmd, self._q6, self._v6)
            sc.step()
            sc.wipe()
            self._tick += 1
            self._sense()
            for cam in self._cams.values():
                cam.tick(self._tick)
        self.stages = self.tracker.observe(sc.snapshot(), self._tick / float(self.cfg.robot_hz))
        return self._observation(), dict(self.stages)
