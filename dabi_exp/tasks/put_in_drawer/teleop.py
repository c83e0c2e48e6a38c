"""One teleoperated demonstration: scripted operator -> leader model <-> follower in pybullet,
four-channel bilateral control at the robot rate, cameras at the camera rate."""

from __future__ import annotations

import numpy as np

from dabi_exp.source.sim.bilateral_loop import record_bilateral
from dabi_exp.source.sim.demos import DemoResult, force_ratio, tracking_error
from dabi_exp.source.sim.motion import u64

from .operator import ScriptedOperator
from .rig import HOME_GRIP, HOME_XYZ, SimRig
from .scene import CAMERA_NAMES
from .stages import empty_stages, update_stages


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
