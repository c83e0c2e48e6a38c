"""One teleoperated demonstration: scripted operator -> leader model <-> follower in pybullet,
four-channel bilateral control at the robot rate, cameras at the camera rate."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .bilateral_loop import record_bilateral
from .operator import ScriptedOperator
from .rig import HOME_GRIP, HOME_XYZ, SimRig, u64
from .scene import CAMERA_NAMES
from .stages import empty_stages, update_stages


@dataclass
class DemoResult:
    robot_t: np.ndarray
    leader: np.ndarray  # float32[T, 15]
    follower: np.ndarray  # float32[T, 15]
    frame_t: dict[str, np.ndarray]  # name -> float64[F] timestamps (robot clock; per camera: jitter, drops)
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
        cfg, sc, dt = self.cfg, self.scene, self.dt
        rng = np.random.default_rng([u64(seed), 11])
        placement, th0 = self.place_object(object_name, seed, start)
        op = None
        if hand is None:
            op = ScriptedOperator(cfg.operator, sc, rng, self.hand_inertia, dt, HOME_XYZ, HOME_GRIP,
                                  variation_rng=np.random.default_rng([u64(seed), 12]))
            hand, total = op.hand, op.duration
        else:
            if max_seconds is None:
                raise ValueError("Teleop.run: a custom hand needs max_seconds")
            total = float(max_seconds)
        duration = total if max_seconds is None else min(total, float(max_seconds))
        n = self.frame_aligned_ticks(duration)
        flags = empty_stages()

        def score(_t: float) -> None:
            nonlocal flags
            flags = update_stages(flags, sc.snapshot(), self.thresholds)

        rec = record_bilateral(self, th0, lambda t, th, om, _tau: hand(t, th, om), n, seed, CAMERA_NAMES,
                               render, on_frame=score)
        L, F, schedules = rec.leader, rec.follower, rec.schedules
        flags = update_stages(flags, sc.snapshot(), self.thresholds)
        # t = tick / robot_hz and frame i at i / camera_hz: both correctly rounded quotients of the
        # same real number, so with an ideal camera robot_t[ratio * i] == frame_t[i] exactly.
        robot_t = np.arange(n, dtype=np.float64) / float(cfg.robot_hz)
        frame_t = {c: schedules[c].t for c in CAMERA_NAMES}
        info = {"tracking_error_rad": tracking_error(L, F), "force_ratio": force_ratio(L, F),
                **placement.as_meta(), "duration_s": float(robot_t[-1]),
                "camera_timing": self.camera_timing.meta(n, schedules)}
        if op is not None:
            info["operator_speed"] = round(float(op.speed), 4)
            info["operator_pauses"] = sum(kind == "pause" for kind, *_ in op.segments)
            info["operator_corrections"] = sum(kind == "correct" for kind, *_ in op.segments)
        return DemoResult(robot_t, L, F, frame_t, rec.frames, flags, int(seed), object_name, info)
