"""Scripted operator: a PD "hand" on the leader that follows a planned Put-in-Drawer trajectory.

The plan is a list of Cartesian segments for the tool point (gripper pointing down) plus a
gripper target; each segment's end point is decided when the segment starts, from what a human
would see (drawer position, object position), and joint targets come from the analytic IK.
Per-demo variation comes from the seed's RNGs: segment timing, waypoint jitter and hand tremor,
and, like a person's, an overall speed, bowed transfer paths, short pauses and small corrections
(a first aim that misses by a few mm, then a short move onto the target).
"""

from __future__ import annotations

import math

import numpy as np

from dabi_exp.source.sim.motion import HandModel, ik_down, min_jerk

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


# Moves between far-apart points at a safe height: where a person's path bows, and where they
# sometimes miss the precise spot on the first try and correct (both harmless up there).
TRANSFERS = frozenset({"approach_handle", "to_object", "to_drawer", "to_hook"})
CORRECTION_S = 0.4  # s (nominal) of one small correction move


def _pair(cfg, key: str, default: tuple[float, float]) -> tuple[float, float]:
    v = cfg.get(key, None)
    lo, hi = (default if v is None else (float(v[0]), float(v[1])))
    if not 0 <= lo <= hi:
        raise ValueError(f"source.operator.{key} must be [low, high] with 0 <= low <= high, got {list(v)}")
    return lo, hi


def correction_error_range(op_cfg) -> tuple[float, float]:
    """``source.operator.correction_error``: the size of a missed move (m), one number or a
    [low, high] range drawn per miss."""
    v = op_cfg.get("correction_error", 0.0)
    if isinstance(v, (int, float)):
        lo = hi = float(v)
    else:
        try:
            lo, hi = (float(x) for x in v)
        except (TypeError, ValueError):
            raise ValueError(f"source.operator.correction_error must be a size in m or [low, high], got {v!r}") from None
    if not 0 <= lo <= hi:
        raise ValueError(f"source.operator.correction_error must be >= 0 m (and low <= high), got {v!r}")
    return lo, hi


def correction_moves(op_cfg) -> frozenset[str]:
    """``source.operator.correction_moves``: the moves that may miss and be corrected (null: the
    transfers between far-apart points, :data:`TRANSFERS`)."""
    v = op_cfg.get("correction_moves", None)
    if v is None:
        return TRANSFERS
    names = [str(n) for n in v] if not isinstance(v, str) else [v]
    known = [n for n, _ in PLAN]
    unknown = [n for n in names if n not in known]
    if unknown or not names:
        raise ValueError(f"source.operator.correction_moves: unknown move(s) {unknown} (or none listed); "
                         f"the operator's moves are {known}")
    return frozenset(names)


def _prob(cfg, key: str) -> float:
    v = float(cfg.get(key, 0.0))
    if not 0 <= v <= 1:
        raise ValueError(f"source.operator.{key} must be a probability in [0, 1], got {v}")
    return v


class ScriptedOperator:
    """``rng`` drives the original per-demo variation (segment timing, waypoint jitter, tremor);
    ``variation_rng`` the person-like one (speed, bowed paths, pauses, corrections), so that with
    those keys at their neutral values a demo is exactly the one recorded before they existed."""

    def __init__(self, op_cfg, scene, rng: np.random.Generator, hand_inertia: np.ndarray, dt: float,
                 start_xyz, start_grip: float, variation_rng: np.random.Generator | None = None):
        self.cfg, self.scene, self.rng, self.dt = op_cfg, scene, rng, dt
        vr = variation_rng if variation_rng is not None else np.random.default_rng(0)
        scale = float(op_cfg.time_scale)
        jit = float(op_cfg.time_jitter)
        base = [d * scale * (1 + rng.uniform(-jit, jit)) for _, d in PLAN]
        self.noise_xy = rng.normal(0, float(op_cfg.waypoint_noise), size=(len(PLAN), 2))
        lo, hi = _pair(op_cfg, "speed_range", (1.0, 1.0))
        if lo <= 0:
            raise ValueError(f"source.operator.speed_range must be positive, got {[lo, hi]}")
        self.speed = float(vr.uniform(lo, hi))
        path_noise = float(op_cfg.get("path_noise", 0.0))
        pause_p, corr_p = _prob(op_cfg, "pause_prob"), _prob(op_cfg, "correction_prob")
        pause_lo, pause_hi = _pair(op_cfg, "pause_s", (0.0, 0.0))
        corr_lo, corr_hi = correction_error_range(op_cfg)
        corr_moves = correction_moves(op_cfg)
        # One entry per segment: (kind, plan index, duration s, bow xyz or None, miss xy or None).
        self.segments: list[tuple[str, int, float, np.ndarray | None, np.ndarray | None]] = []
        for i, (name, _) in enumerate(PLAN):
            draws = vr.random(4)  # same draws whatever the probabilities: demos stay comparable
            if i > 0 and draws[0] < pause_p:
                self.segments.append(("pause", i, pause_lo + (pause_hi - pause_lo) * float(draws[1]), None, None))
            bow = miss = None
            if name in TRANSFERS and path_noise > 0:
                b = vr.normal(0, path_noise, 3)
                bow = np.array([b[0], b[1], abs(b[2])])  # bows sideways and up, never down
            if name in corr_moves and draws[2] < corr_p and corr_hi > 0:
                ang = 2 * math.pi * float(draws[3])
                # a range draws the miss's size too (one more draw, only then: a fixed size keeps
                # the demos recorded before ranges existed)
                size = corr_lo if corr_lo == corr_hi else float(vr.uniform(corr_lo, corr_hi))
                miss = size * np.array([math.cos(ang), math.sin(ang)])
            self.segments.append(("move", i, base[i] / self.speed, bow, miss))
            if miss is not None:
                self.segments.append(("correct", i, CORRECTION_S * scale / self.speed, None, None))
        self.durations = [d for _, _, d, _, _ in self.segments]
        self.hand_model = HandModel(op_cfg, hand_inertia, dt)
        self.settle = float(op_cfg.settle)
        self.seg = -1
        self.seg_t0 = self.settle
        self.p0 = self.p1 = np.asarray(start_xyz, dtype=float)
        self.g0 = self.g1 = float(start_grip)
        self.bow = None
        self.theta_prev = np.append(ik_down(self.p0), self.g0)
        self.duration = self.settle + sum(self.durations)
        self._pull_start_q = 0.0

    # -- geometry the operator "sees" ---------------------------------------------------------
    def _hook_x(self, drawer_q: float) -> float:
        g = self.scene.geom
        return g.front_x - g.panel_thick - g.handle_gap / 2 - drawer_q

    def _cy(self) -> float:
        return self.scene.geom.center_y

    def _hook_z(self) -> float:
        return self.scene.geom.handle_z - 0.012

    def _end(self, name: str, i: int):
        c, sc = self.cfg, self.scene
        x, y, z = self.p1
        nx, ny = self.noise_xy[i]
        q = sc.drawer_q()
        if name == "approach_handle":
            return np.array([self._hook_x(q) + nx * 0.5, self._cy() + ny, c.safe_z]), c.gripper_hook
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
            return np.array([xm + nx, self._cy() + ny, c.carry_z]), self.g1
        if name == "lower_place":
            zp = sc.geom.floor_z + sc.object_half_height + 0.006
            return np.array([x, y, zp]), self.g1
        if name == "release":
            return self.p1.copy(), c.gripper_open
        if name == "to_hook":
            return np.array([self._hook_x(q) + nx * 0.3, self._cy() + ny * 0.3, c.safe_z]), c.gripper_hook
        if name == "push":
            return np.array([self._hook_x(-c.push_past), y, z]), self.g1
        if name == "hold":
            return self.p1.copy(), self.g1
        if name == "retreat":
            return np.array([x - 0.02, y, c.safe_z]), self.g1
        raise KeyError(name)

    @property
    def segment_name(self) -> str:
        if 0 <= self.seg < len(self.segments):
            kind, i = self.segments[self.seg][:2]
            return PLAN[i][0] if kind == "move" else f"{kind}:{PLAN[i][0]}"
        return "settle" if self.seg < 0 else "done"

    def _start_segment(self) -> None:
        kind, i, _, bow, miss = self.segments[self.seg]
        self.p0, self.g0 = self.p1, self.g1
        self.bow = bow
        if kind == "pause":  # hold still where the hand is
            return
        p1, g1 = self._end(PLAN[i][0], i)  # "correct" aims again at the true target, from here
        p1 = np.asarray(p1, dtype=float)
        if miss is not None:
            p1 = p1 + np.array([miss[0], miss[1], 0.0])
        self.p1, self.g1 = p1, float(g1)

    def target(self, t: float) -> np.ndarray:
        """Planned leader channels (4 joint angles + gripper) at time ``t``."""
        n = len(self.segments)
        while self.seg < n and t >= self.seg_t0 + (self.durations[self.seg] if self.seg >= 0 else 0.0):
            if self.seg >= 0:
                self.seg_t0 += self.durations[self.seg]
            self.seg += 1
            if self.seg < n:
                self._start_segment()
        if self.seg < 0 or self.seg >= n:
            return np.append(ik_down(self.p1), self.g1)
        s = min_jerk((t - self.seg_t0) / self.durations[self.seg])
        xyz = self.p0 + s * (self.p1 - self.p0)
        if self.bow is not None:  # a person's path between two points is not a straight line
            xyz = xyz + math.sin(math.pi * s) * self.bow
        return np.append(ik_down(xyz), self.g0 + s * (self.g1 - self.g0))

    def hand(self, t: float, theta_l: np.ndarray, omega_l: np.ndarray) -> np.ndarray:
        """Torque of the operator's hand on the leader at time ``t``."""
        th = self.target(t)
        om = (th - self.theta_prev) / self.dt
        self.theta_prev = th
        return self.hand_model.torque(self.rng, th, om, theta_l, omega_l)

    def done(self, t: float) -> bool:
        return t >= self.duration
