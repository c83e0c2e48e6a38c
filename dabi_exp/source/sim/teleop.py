"""One teleoperated demonstration: scripted operator -> leader model <-> follower in pybullet,
four-channel bilateral control at the robot rate, cameras at the camera rate."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from . import kinematics as K
from .control import JointObserver, LeaderModel, bilateral_refs, encoder
from .operator import ScriptedOperator
from .rig import HOME_GRIP, HOME_XYZ, SimRig, u64
from .scene import CAMERA_NAMES
from .stages import empty_stages, update_stages


@dataclass
class DemoResult:
    robot_t: np.ndarray
    leader: np.ndarray  # float32[T, 15]
    follower: np.ndarray  # float32[T, 15]
    frame_t: np.ndarray
    frames: dict[str, np.ndarray]  # name -> uint8[F, H, W, 3] (empty dict when not rendered)
    stages: dict[str, bool]
    seed: int
    object_name: str
    info: dict = field(default_factory=dict)

    @property
    def success(self) -> bool:
        return all(self.stages.values())


def tracking_error(leader: np.ndarray, follower: np.ndarray) -> float:
    """Mean |θ_l − θ_f| over the 4 arm joints (rad)."""
    return float(np.mean(np.abs(leader[:, :4] - follower[:, :4])))


def force_ratio(leader: np.ndarray, follower: np.ndarray, channels=slice(0, 5)) -> float:
    """‖τ_l + τ_f‖ / (‖τ_l‖ + ‖τ_f‖) over a demo (Frobenius norms); 0 = perfect action-reaction."""
    tl, tf = leader[:, 10:15][:, channels], follower[:, 10:15][:, channels]
    return float(np.linalg.norm(tl + tf) / (np.linalg.norm(tl) + np.linalg.norm(tf) + 1e-12))


class Teleop(SimRig):
    """Reusable rig (one pybullet client). ``run(object_name, seed, render)`` records one demo."""

    def __init__(self, source_cfg):
        super().__init__(source_cfg)
        # Inertia the operator's hand moves: with DOBs both sides act as J_n, and the force channel
        # makes the pair's common mode obey 2 J_n θ̈ = Kf τ_hand.
        self.hand_inertia = 2 * self.params.nominal_inertia / np.maximum(self.params.kf, 0.05)

    def run(self, object_name: str, seed: int, render: bool = True, max_seconds: float | None = None,
            hand=None, start: np.ndarray | None = None) -> DemoResult:
        """Record one demo. ``hand(t, θ_l, ω_l) -> torque[5]`` and ``start`` (5 channels) replace
        the scripted operator and the home pose (for tests); then ``max_seconds`` is required."""
        cfg, prm, sc, dt = self.cfg, self.params, self.scene, self.dt
        rng = np.random.default_rng([u64(seed), 11])
        xy, yaw, th0 = self.place_object(object_name, seed, start)
        lead_cfg = cfg.control.leader
        leader = LeaderModel(lead_cfg.inertia, lead_cfg.damping, K.LOWER, K.UPPER, th0, dt)
        if hand is None:
            op = ScriptedOperator(cfg.operator, sc, rng, self.hand_inertia, dt, HOME_XYZ, HOME_GRIP)
            hand, total = op.hand, op.duration
        else:
            if max_seconds is None:
                raise ValueError("Teleop.run: a custom hand needs max_seconds")
            total = float(max_seconds)
        q6, v6 = sc.read()
        grav = sc.gravity(q6)
        enc = prm.encoder_counts
        obs_f = JointObserver(prm, encoder(sc.to_channels(q6), enc))
        obs_l = JointObserver(prm, encoder(leader.theta, enc))
        obs_f.reset_bias(grav, grav)
        obs_l.reset_bias(np.zeros(5), np.zeros(5))
        cmd_f, cmd_l = grav.copy(), np.zeros(5)
        duration = total if max_seconds is None else min(total, float(max_seconds))
        n = self.frame_aligned_ticks(duration)
        L = np.empty((n, 15), np.float32)
        F = np.empty((n, 15), np.float32)
        n_frames = (n - 1) // self.ratio + 1
        frames = {c: np.empty((n_frames, sc.h, sc.w, 3), np.uint8) for c in CAMERA_NAMES} if render else {}
        flags = empty_stages()
        lim = prm.torque_limit
        for k in range(n):
            t = k * dt
            q6, v6 = sc.read()
            th_f = encoder(sc.to_channels(q6), enc)  # measured angles (what is recorded)
            th_l = encoder(leader.theta, enc)
            grav = sc.gravity(q6)
            obs_f.update(th_f, cmd_f, grav)
            obs_l.update(th_l, cmd_l, leader.b * obs_l.omega)  # modelled viscous friction
            L[k, :5], L[k, 5:10], L[k, 10:] = th_l, obs_l.omega, obs_l.tau_res
            F[k, :5], F[k, 5:10], F[k, 10:] = th_f, obs_f.omega, obs_f.tau_res
            if k % self.ratio == 0:
                if render:
                    for c in CAMERA_NAMES:
                        frames[c][k // self.ratio] = sc.render(c)
                flags = update_stages(flags, sc.snapshot(), self.thresholds)
            ref_l, ref_f = bilateral_refs(prm, th_l, obs_l.omega, obs_l.tau_res,
                                          th_f, obs_f.omega, obs_f.tau_res)
            cmd_l = np.clip(ref_l + obs_l.tau_dis, -lim, lim)
            cmd_f = np.clip(ref_f + obs_f.tau_dis, -lim, lim)
            leader.step(cmd_l, hand(t, leader.theta, leader.omega))  # the hand touches the true arm
            sc.apply(cmd_f, q6, v6)
            sc.step()
        flags = update_stages(flags, sc.snapshot(), self.thresholds)
        # t = tick / robot_hz and frame i at i / camera_hz: both correctly rounded quotients of the
        # same real number, so robot_t[ratio * i] == frame_t[i] exactly (synchronised streams).
        robot_t = np.arange(n, dtype=np.float64) / float(cfg.robot_hz)
        frame_t = np.arange(n_frames, dtype=np.float64) / float(cfg.camera_hz)
        info = {"tracking_error_rad": tracking_error(L, F), "force_ratio": force_ratio(L, F),
                "object_xy": [float(v) for v in xy], "object_yaw": yaw, "duration_s": float(robot_t[-1])}
        return DemoResult(robot_t, L, F, frame_t, frames, flags, int(seed), object_name, info)
