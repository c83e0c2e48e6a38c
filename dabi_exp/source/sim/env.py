"""Rollout environment for trained policies (Bi-ACT style): the policy's predicted leader
(θ, ω, τ) replaces the leader in the follower's four-channel controller."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from dabi_exp.tasks.seam import TaskEnv

from .camera_timing import LiveCamera
from .control import JointObserver, encoder, follower_ref
from .placement import Placement, draw_placement, in_demo_range
from .rig import SimRig
from .scene import CAMERA_NAMES, channel_limits
from .stages import empty_stages, update_stages


@dataclass
class Observation:
    images: dict[str, np.ndarray]  # name -> uint8[H, W, 3] RGB (the latest frame that has arrived)
    state: np.ndarray  # float32[15] follower [angle x5, velocity x5, torque x5] at the query tick
    t: float  # s since reset (robot clock)
    image_t: dict[str, float] | None = None  # name -> timestamp of the frame in ``images``


class PutInDrawerEnv(SimRig, TaskEnv):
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

    camera_names: tuple[str, ...] = CAMERA_NAMES
    source_kinds = ("sim",)  # built from a sim source config (scene, rates, image size)

    @property
    def camera_hz(self) -> float:
        return float(self.cfg.camera_hz)

    # a TaskEnv: built with source_cfg= (and the evaluation's placement_range=) by the task
    def __init__(self, source_cfg, placement_range: float = 1.0, render: bool = True):
        super().__init__(source_cfg)
        if not float(placement_range) > 0:
            raise ValueError(f"eval.placement_range must be positive, got {placement_range}")
        self.placement_range = float(placement_range)
        self.render = bool(render)
        self.joint_limits = channel_limits()  # (lower[5], upper[5]) of the angle channels
        self.stages = empty_stages()
        self.object_name: str | None = None
        self.placement: Placement | None = None
        self._cams: dict[str, LiveCamera] = {}
        self._tick = 0

    def placement_record(self) -> dict:
        """This rollout's placement as evaluation records it per trial (world m, rad)."""
        if self.placement is None:
            raise RuntimeError("PutInDrawerEnv.placement_record called before reset")
        return {**self.placement.as_meta(), "in_demo_range": in_demo_range(self.cfg.scene, self.placement)}

    # -- helpers -------------------------------------------------------------------------------
    def _sense(self) -> None:
        sc = self.scene
        self._q6, self._v6 = sc.read()
        self._theta = encoder(sc.to_channels(self._q6), self.params.encoder_counts)
        self._obs.update(self._theta, self._cmd, sc.gravity(self._q6))

    def _state(self) -> np.ndarray:
        o = self._obs
        return np.concatenate([self._theta, o.omega, o.tau_res]).astype(np.float32)

    def _observation(self) -> Observation:
        k = self._tick
        images = {c: cam.arrived(k) for c, cam in self._cams.items()}
        image_t = {c: cam.latest_t for c, cam in self._cams.items()}
        return Observation(images, self._state(), k / float(self.cfg.robot_hz), image_t)

    def _camera_tick(self) -> None:
        for cam in self._cams.values():
            cam.tick(self._tick)

    # -- API -------------------------------------------------------------------------------------
    def reset(self, object_name: str, seed: int) -> Observation:
        from dabi_exp.tasks.put_in_drawer.objects import check_object_names

        check_object_names([object_name], "PutInDrawerEnv.reset")
        pl, _ = self.place_object(object_name, seed, range_scale=self.placement_range)
        sc = self.scene
        self.object_name, self.placement = object_name, pl
        self._cams = {c: LiveCamera(self.camera_timing, seed, ci, (lambda c=c: sc.render(c)))
                      for ci, c in enumerate(CAMERA_NAMES)} if self.render else {}
        q6, _ = sc.read()
        grav = sc.gravity(q6)
        self._obs = JointObserver(self.params, encoder(sc.to_channels(q6), self.params.encoder_counts))
        self._obs.reset_bias(grav, grav)
        self._cmd = grav.copy()
        self._tick = 0
        self._sense()
        self._camera_tick()
        self.stages = update_stages(empty_stages(), sc.snapshot(), self.thresholds)
        return self._observation()

    def step(self, leader_ref) -> tuple[Observation, dict[str, bool]]:
        """Run ``ratio`` control ticks with ``leader_ref`` = [θ x5, ω x5, τ x5] held as the leader,
        then return the next observation and the cumulative stage flags."""
        if self.object_name is None:
            raise RuntimeError("PutInDrawerEnv.step called before reset")
        ref = np.asarray(leader_ref, dtype=float).reshape(15)
        if not np.all(np.isfinite(ref)):
            raise ValueError(f"PutInDrawerEnv.step: leader_ref has NaN/inf: {ref}")
        lo, hi = self.joint_limits
        th_ref = np.clip(ref[:5], lo, hi)
        om_ref, tau_ref = ref[5:10], np.clip(ref[10:], -self.params.torque_limit, self.params.torque_limit)
        prm, sc, lim = self.params, self.scene, self.params.torque_limit
        for _ in range(self.ratio):
            o = self._obs
            r = follower_ref(prm, th_ref, om_ref, tau_ref, self._theta, o.omega, o.tau_res)
            self._cmd = np.clip(r + o.tau_dis, -lim, lim)
            sc.apply(self._cmd, self._q6, self._v6)
            sc.step()
            self._tick += 1
            self._sense()
            self._camera_tick()
        self.stages = update_stages(self.stages, sc.snapshot(), self.thresholds)
        return self._observation(), dict(self.stages)

    def __enter__(self) -> PutInDrawerEnv:
        return self

    def __exit__(self, *exc) -> None:
        self.close()
