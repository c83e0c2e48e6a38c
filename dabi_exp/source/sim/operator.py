"""Scripted operator: a PD "hand" on the leader that follows a planned Put-in-Drawer trajectory.

The plan is a list of Cartesian segments for the tool point (gripper pointing down) plus a
gripper target; each segment's end point is decided when the segment starts, from what a human
would see (drawer position, object position), and joint targets come from the analytic IK.
Per-demo variation (segment timing, waypoint jitter, hand tremor) comes from the seed's RNG.
"""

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


# (name, nominal duration s). The planner method "_end_<name>" returns (xyz, gripper).
PLAN: tuple[tuple[str, float], ...] = (
    ("approach_handle", 1.2),
    ("lower_hook", 0.7),
    ("pull", 1.6),
    ("lift_hook", 0.6),
    ("to_object", 1.3),
    ("lower_object", 0.8),
    ("grasp", 0.6),
    ("lift", 0.8),
    ("to_drawer", 1.3),
    ("lower_place", 0.7),
    ("release", 0.5),
    ("lift_release", 0.6),
    ("to_hook", 1.0),
    ("lower_hook2", 0.7),
    ("push", 1.5),
    ("hold", 0.3),
    ("retreat", 0.7),
)


class ScriptedOperator:
    def __init__(self, op_cfg, scene, rng: np.random.Generator, hand_inertia: np.ndarray, dt: float,
                 start_xyz, start_grip: float):
        self.cfg, self.scene, self.rng, self.dt = op_cfg, scene, rng, dt
        scale = float(op_cfg.time_scale)
        jit = float(op_cfg.time_jitter)
        self.durations = [d * scale * (1 + rng.uniform(-jit, jit)) for _, d in PLAN]
        self.noise_xy = rng.normal(0, float(op_cfg.waypoint_noise), size=(len(PLAN), 2))
        om = np.asarray(op_cfg.hand_omega, dtype=float)
        self.kp = hand_inertia * om**2
        self.kd = hand_inertia * 2 * float(op_cfg.hand_zeta) * om
        self.tremor_std = np.asarray(op_cfg.force_noise, dtype=float)
        self.tremor = np.zeros(5)
        self.tremor_a = float(op_cfg.tremor_cutoff) * dt
        self.settle = float(op_cfg.settle)
        self.seg = -1
        self.seg_t0 = self.settle
        self.p0 = self.p1 = np.asarray(start_xyz, dtype=float)
        self.g0 = self.g1 = float(start_grip)
        self.theta_prev = np.append(ik_down(self.p0), self.g0)
        self.duration = self.settle + sum(self.durations)
        self._pull_start_q = 0.0

    # -- geometry the operator "sees" ---------------------------------------------------------
    def _hook_x(self, drawer_q: float) -> float:
        g = self.scene.geom
        return g.front_x - g.panel_thick - g.handle_gap / 2 - drawer_q

    def _hook_z(self) -> float:
        return self.scene.geom.handle_z - 0.012

    def _end(self, name: str, i: int):
        c, sc = self.cfg, self.scene
        x, y, z = self.p1
        nx, ny = self.noise_xy[i]
        q = sc.drawer_q()
        if name == "approach_handle":
            return np.array([self._hook_x(q) + nx * 0.5, ny, c.safe_z]), c.gripper_hook
        if name in ("lower_hook", "lower_hook2"):
            return np.array([x, y, self._hook_z()]), self.g1
        if name == "pull":
            return np.array([x - (c.open_target - q), y, z]), self.g1
        if name in ("lift_hook", "lift_release"):
            g = c.gripper_hook if name == "lift_release" else self.g1
            return np.array([x, y, c.safe_z]), g
        if name == "to_object":
            o, _ = sc.object_pose()
            return np.array([o[0] + nx, o[1] + ny, c.safe_z]), c.gripper_open
        if name == "lower_object":
            o, _ = sc.object_pose()
            zg = max(o[2], 0.009)  # tool at the object's centre, fingertips clear of the table
            return np.array([o[0], o[1], zg]), self.g1
        if name == "grasp":
            return self.p1.copy(), c.gripper_closed
        if name == "lift":
            return np.array([x, y, c.carry_z]), self.g1
        if name == "to_drawer":
            g = sc.geom
            x0 = g.front_x - q + g.inner_x[0]
            xm = 0.5 * (x0 + g.front_x - 0.01)
            return np.array([xm + nx, ny, c.carry_z]), self.g1
        if name == "lower_place":
            zp = sc.geom.floor_z + sc.object_half_height + 0.006
            return np.array([x, y, zp]), self.g1
        if name == "release":
            return self.p1.copy(), c.gripper_open
        if name == "to_hook":
            return np.array([self._hook_x(q) + nx * 0.3, ny * 0.3, c.safe_z]), c.gripper_hook
        if name == "push":
            return np.array([self._hook_x(-c.push_past), y, z]), self.g1
        if name == "hold":
            return self.p1.copy(), self.g1
        if name == "retreat":
            return np.array([x - 0.02, y, c.safe_z]), self.g1
        raise KeyError(name)

    @property
    def segment_name(self) -> str:
        return PLAN[self.seg][0] if 0 <= self.seg < len(PLAN) else ("settle" if self.seg < 0 else "done")

    def target(self, t: float) -> np.ndarray:
        """Planned leader channels (4 joint angles + gripper) at time ``t``."""
        while self.seg < len(PLAN) and t >= self.seg_t0 + (self.durations[self.seg] if self.seg >= 0 else 0.0):
            if self.seg >= 0:
                self.seg_t0 += self.durations[self.seg]
            self.seg += 1
            if self.seg < len(PLAN):
                self.p0, self.g0 = self.p1, self.g1
                p1, g1 = self._end(PLAN[self.seg][0], self.seg)
                self.p1, self.g1 = np.asarray(p1, dtype=float), float(g1)
        if self.seg < 0 or self.seg >= len(PLAN):
            return np.append(ik_down(self.p1), self.g1)
        s = min_jerk((t - self.seg_t0) / self.durations[self.seg])
        xyz = self.p0 + s * (self.p1 - self.p0)
        return np.append(ik_down(xyz), self.g0 + s * (self.g1 - self.g0))

    def hand(self, t: float, theta_l: np.ndarray, omega_l: np.ndarray) -> np.ndarray:
        """Torque of the operator's hand on the leader at time ``t``."""
        th = self.target(t)
        om = (th - self.theta_prev) / self.dt
        self.theta_prev = th
        self.tremor += self.tremor_a * (self.rng.normal(0, 1, 5) * self.tremor_std * math.sqrt(2 / self.tremor_a)
                                        - self.tremor)
        return self.kp * (th - theta_l) + self.kd * (om - omega_l) + self.tremor

    def done(self, t: float) -> bool:
        return t >= self.duration
