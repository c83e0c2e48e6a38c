"""The two 1 kHz loops every sim task runs, whatever its world.

- :func:`record_bilateral`: a demonstration. The operator's hand moves the leader model, the
  four-channel bilateral controller couples it to the follower in pybullet, both sides' angle,
  velocity and reaction torque are logged every tick and the cameras render on the camera clock.
- :class:`FollowerRollout`: a rollout. A policy's leader (θ, ω, τ) reference replaces the leader
  in the follower's side of the same controller, one camera period per call.

A task brings its rig (``scene``, ``params``, ``camera_timing``, ``ratio``, ``dt``; see
:class:`~dabi_exp.source.sim.rig.BilateralRig`) and hooks for what its world adds per tick (scoring
its stages, wiping its marks), so a new sim task writes neither loop again. The order of the
operations inside each tick is part of the recorded data: changing it changes every demo's bytes.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from . import kinematics as K
from .camera_timing import LiveCamera
from .control import JointObserver, LeaderModel, bilateral_refs, encoder, follower_ref


@dataclass
class Observation:
    images: dict[str, np.ndarray]  # name -> uint8[H, W, 3] RGB (the latest frame that has arrived)
    state: np.ndarray  # float32[15] follower [angle x5, velocity x5, torque x5] at the query tick
    t: float  # s since reset (robot clock)
    image_t: dict[str, float] | None = None  # name -> timestamp of the frame in ``images``


@dataclass
class BilateralRecording:
    leader: np.ndarray  # float32[T, 15] [θ x5, ω x5, τ x5] of the leader
    follower: np.ndarray  # float32[T, 15] the same of the follower
    schedules: dict  # camera -> CameraSchedule (kept frames' stamps and the ticks they show)
    frames: dict[str, np.ndarray]  # camera -> uint8[F, H, W, 3]; empty when not rendered


def frames_by_tick(content_tick: np.ndarray) -> dict[int, tuple[int, int]]:
    """tick -> [first, end) of the kept frames that show that tick's scene."""
    ticks, first = np.unique(content_tick, return_index=True)
    ends = np.append(first[1:], len(content_tick))
    return {int(t): (int(a), int(b)) for t, a, b in zip(ticks, first, ends)}


def record_bilateral(rig, th0, hand: Callable, n_ticks: int, seed: int, camera_names, render: bool = True,
                     on_tick: Callable[[int], None] | None = None,
                     on_frame: Callable[[float], None] | None = None,
                     after_step: Callable[[], None] | None = None) -> BilateralRecording:
    """Record ``n_ticks`` control ticks of teleoperation from the rig's current world, the leader
    starting at ``th0`` (5 channels). ``hand(t, θ_l, ω_l, τ_l) -> torque[5]`` is the operator's
    hand on the true leader (``τ_l`` its reaction-torque estimate: what the operator feels).
    Hooks: ``on_tick(k)`` after tick k's sensing (log what the world measures), ``on_frame(t)``
    at every camera-period tick (score stages), ``after_step()`` after each physics step."""
    cfg, prm, sc = rig.cfg, rig.params, rig.scene
    leader = LeaderModel(cfg.control.leader.inertia, cfg.control.leader.damping, K.LOWER, K.UPPER, th0, rig.dt)
    q6, v6 = sc.read()
    grav = sc.gravity(q6)
    enc = prm.encoder_counts
    obs_f = JointObserver(prm, encoder(sc.to_channels(q6), enc))
    obs_l = JointObserver(prm, encoder(leader.theta, enc))
    obs_f.reset_bias(grav, grav)
    obs_l.reset_bias(np.zeros(5), np.zeros(5))
    cmd_f, cmd_l = grav.copy(), np.zeros(5)
    n = int(n_ticks)
    L = np.empty((n, 15), np.float32)
    F = np.empty((n, 15), np.float32)
    # Which frames each camera keeps, when they were stamped and which tick's scene they show.
    schedules = {c: rig.camera_timing.schedule(n, seed, ci) for ci, c in enumerate(camera_names)}
    frames = {c: np.empty((len(schedules[c].t), sc.h, sc.w, 3), np.uint8) for c in camera_names} \
        if render else {}
    # frames due at each tick, per camera (content ticks are non-decreasing)
    render_at = {c: frames_by_tick(schedules[c].content_tick) for c in camera_names} if render else {}
    lim = prm.torque_limit
    for k in range(n):
        t = k * rig.dt
        q6, v6 = sc.read()
        th_f = encoder(sc.to_channels(q6), enc)  # measured angles (what is recorded)
        th_l = encoder(leader.theta, enc)
        obs_f.update(th_f, cmd_f, sc.gravity(q6))
        obs_l.update(th_l, cmd_l, leader.b * obs_l.omega)  # modelled viscous friction
        L[k, :5], L[k, 5:10], L[k, 10:] = th_l, obs_l.omega, obs_l.tau_res
        F[k, :5], F[k, 5:10], F[k, 10:] = th_f, obs_f.omega, obs_f.tau_res
        if on_tick is not None:
            on_tick(k)
        for c, due in render_at.items():
            span = due.get(k)
            if span is not None:
                frames[c][span[0]:span[1]] = sc.render(c)
        if on_frame is not None and k % rig.ratio == 0:
            on_frame(t)
        ref_l, ref_f = bilateral_refs(prm, th_l, obs_l.omega, obs_l.tau_res, th_f, obs_f.omega, obs_f.tau_res)
        cmd_l = np.clip(ref_l + obs_l.tau_dis, -lim, lim)
        cmd_f = np.clip(ref_f + obs_f.tau_dis, -lim, lim)
        leader.step(cmd_l, hand(t, leader.theta, leader.omega, obs_l.tau_res))  # the hand touches the true arm
        sc.apply(cmd_f, q6, v6)
        sc.step()
        if after_step is not None:
            after_step()
    return BilateralRecording(L, F, schedules, frames)


class FollowerRollout:
    """The follower side of one rollout, started on the rig's current world: its observers and
    controller from rest under gravity, and each camera as it records (the observation holds the
    latest frame whose timestamp has passed; ``render=False`` keeps none). :meth:`step` holds a
    leader reference for one camera period."""

    def __init__(self, rig, seed: int, camera_names, render: bool = True):
        self.rig = rig
        sc = rig.scene
        self.cams = {c: LiveCamera(rig.camera_timing, seed, ci, (lambda c=c: sc.render(c)))
                     for ci, c in enumerate(camera_names)} if render else {}
        q6, _ = sc.read()
        grav = sc.gravity(q6)
        self.obs = JointObserver(rig.params, encoder(sc.to_channels(q6), rig.params.encoder_counts))
        self.obs.reset_bias(grav, grav)
        self.cmd = grav.copy()
        self.tick = 0
        self._sense()
        self._camera_tick()

    @property
    def t(self) -> float:
        return self.tick / float(self.rig.cfg.robot_hz)

    def _sense(self) -> None:
        sc = self.rig.scene
        self._q6, self._v6 = sc.read()
        self.theta = encoder(sc.to_channels(self._q6), self.rig.params.encoder_counts)
        self.obs.update(self.theta, self.cmd, sc.gravity(self._q6))

    def _camera_tick(self) -> None:
        for cam in self.cams.values():
            cam.tick(self.tick)

    def state(self) -> np.ndarray:
        o = self.obs
        return np.concatenate([self.theta, o.omega, o.tau_res]).astype(np.float32)

    def observation(self) -> Observation:
        k = self.tick
        images = {c: cam.arrived(k) for c, cam in self.cams.items()}
        image_t = {c: cam.latest_t for c, cam in self.cams.items()}
        return Observation(images, self.state(), self.t, image_t)

    def step(self, leader_ref, joint_limits, who: str, after_step: Callable[[], None] | None = None,
             force_channel: bool = True) -> None:
        """Run one camera period (``rig.ratio`` ticks) with ``leader_ref`` = [θ x5, ω x5, τ x5]
        held as the leader: angles clipped to ``joint_limits``, torques to the torque limit.
        ``who`` names the caller in the error a non-finite reference raises. ``force_channel``
        False drops the reference torque: the force error is held at zero (τ_ref = -τ_f every
        tick), so the follower tracks the predicted position only (a diagnostic of how much a
        rollout rides on the predicted torque)."""
        ref = np.asarray(leader_ref, dtype=float).reshape(15)
        if not np.all(np.isfinite(ref)):
            raise ValueError(f"{who}: leader_ref has NaN/inf: {ref}")
        prm, sc = self.rig.params, self.rig.scene
        lim = prm.torque_limit
        lo, hi = joint_limits
        th_ref, om_ref, tau_ref = np.clip(ref[:5], lo, hi), ref[5:10], np.clip(ref[10:], -lim, lim)
        for _ in range(self.rig.ratio):
            o = self.obs
            if not force_channel:
                tau_ref = -o.tau_res
            r = follower_ref(prm, th_ref, om_ref, tau_ref, self.theta, o.omega, o.tau_res)
            self.cmd = np.clip(r + o.tau_dis, -lim, lim)
            sc.apply(self.cmd, self._q6, self._v6)
            sc.step()
            if after_step is not None:
                after_step()
            self.tick += 1
            self._sense()
            self._camera_tick()
