"""Motion helpers every sim task's scripted operator and rig use: the tool-down IK, the
minimum-jerk profile, the operator hand's PD gains and tremor filter, and the seed hash that keeps
per-purpose RNG streams apart."""

from __future__ import annotations

import math

import numpy as np

from . import kinematics as K

PITCH_DOWN = math.pi / 2


def ik_down(xyz, prev=None) -> np.ndarray:
    """IK with the tool pointing down, tilting up by small steps where that is out of reach."""
    for k in range(20):
        try:
            return K.inverse_kinematics(xyz, PITCH_DOWN - 0.04 * k)
        except ValueError:
            continue
    raise ValueError(f"scripted operator: no IK solution near {np.round(xyz, 3)}")


def min_jerk(s: float) -> float:
    s = min(max(s, 0.0), 1.0)
    return s * s * s * (10 - 15 * s + 6 * s * s)


def u64(seed: int) -> int:
    """Any int seed (negative too) as a SeedSequence-friendly non-negative int."""
    return int(seed) & 0xFFFFFFFFFFFFFFFF


class HandModel:
    """The operator's hand on the leader: a PD spring (``hand_omega`` rad/s per channel, damping
    ratio ``hand_zeta``) on a hand of inertia ``hand_inertia``, plus a low-pass filtered force
    tremor (SD ``force_noise`` N per channel, cutoff ``tremor_cutoff`` Hz) at control step ``dt``."""

    def __init__(self, op_cfg, hand_inertia, dt: float):
        om = np.asarray(op_cfg.hand_omega, dtype=float)
        self.kp = hand_inertia * om**2
        self.kd = hand_inertia * 2 * float(op_cfg.hand_zeta) * om
        self.tremor_std = np.asarray(op_cfg.force_noise, dtype=float)
        self.tremor = np.zeros(5)
        self.tremor_a = float(op_cfg.tremor_cutoff) * dt

    def torque(self, rng: np.random.Generator, th, om, theta_l, omega_l, push=None) -> np.ndarray:
        """The hand's torque on the leader pulling it toward (``th``, ``om``), plus ``push`` (a
        task's own force, or None), plus the tremor advanced one step with ``rng``."""
        self.tremor += self.tremor_a * (rng.normal(0, 1, 5) * self.tremor_std * math.sqrt(2 / self.tremor_a)
                                        - self.tremor)
        spring = self.kp * (th - theta_l) + self.kd * (om - omega_l)
        if push is not None:
            spring = spring + push
        return spring + self.tremor
