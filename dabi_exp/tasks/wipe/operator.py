"""Scripted wipe operator: a PD "hand" on the leader that wipes the patch it sees, pressing with
the force it feels.

The plan is a list of tool-point segments (the tool pointing down): over the patch's first lane,
down to just above the table, then strokes back and forth along x, lane by lane across the patch
(its bounding box plus a margin), then up and home. While the eraser is meant to be on the table
the hand does not follow a planned height: it presses deeper or softer by how far the force it
feels through the leader is from the pressure it aims for (an integral controller on the
leader's reaction-torque estimate mapped to a vertical force through the leader's Jacobian), so
the demos carry the reaction torques of a real contact, not a scripted follower force.

Per-demo variation (from the seed): the pressure aimed for, the stroke speed, how much the lanes
overlap, which side it starts from, segment timing and hand tremor.
"""

from __future__ import annotations

import math

import numpy as np

from dabi_exp.source.sim import kinematics as K
from dabi_exp.source.sim.motion import HandModel, ik_down, min_jerk

from .scene import ERASER_HALF, ERASER_REACH

LANE_SLACK = 0.006  # m of the patch's width the lanes cover beyond it (the follower wanders a little)
STROKE_DWELL_S = 0.25  # s held at each stroke's end, still pressing
# A short stroke is not rushed: the follower drags the eraser on the table and lags a fast move
MIN_STROKE_S, MIN_LANE_CHANGE_S = 0.8, 0.5
PUSH_MAX_N = 8.0  # the most a hand pushes down with


def tool_jacobian(q4: np.ndarray) -> np.ndarray:
    """d(tool xyz)/d(arm angles), 3 x 4: each revolute joint's axis crossed with the lever from
    it to the tool point (joint1 turns about z, joints 2-4 about their frame's y)."""
    frames = K.link_frames(q4)
    tool = frames[-1][0]
    out = np.empty((3, 4))
    for j in range(4):
        pos, rot = frames[j]
        axis = np.array([0.0, 0.0, 1.0]) if j == 0 else rot[:, 1]
        out[:, j] = np.cross(axis, tool - pos)
    return out


def felt_down_force(jac: np.ndarray, tau_l: np.ndarray) -> float:
    """N the leader is held back with, downward at the tool (``jac``: the leader's
    :func:`tool_jacobian`): the operator pushes the leader down (its recorded torque is the
    torque it applies to the hand, -J^T F_hand) and, through the force channel, feels the
    follower's contact."""
    # least squares of tau = J^T f (4 torques, 3 force components): f = (J J^T)^-1 J tau
    f_hand = np.linalg.solve(jac @ jac.T, jac @ -np.asarray(tau_l[:4], dtype=float))
    return float(-f_hand[2])


def _pair(cfg, key: str) -> tuple[float, float]:
    lo, hi = (float(v) for v in cfg[key])
    if not 0 <= lo <= hi:
        raise ValueError(f"source.operator.{key} must be [low, high] with 0 <= low <= high, got {[lo, hi]}")
    return lo, hi


class WipeOperator:
    """``hand(t, θ_l, ω_l, τ_l)`` -> torque on the leader; ``duration`` s in all."""

    def __init__(self, op_cfg, patch_xy, patch_yaw: float, patch_size, rng: np.random.Generator,
                 hand_inertia: np.ndarray, dt: float, start_xyz, grip: float):
        self.rng, self.dt = rng, dt
        f_lo, f_hi = _pair(op_cfg, "force_range")
        v_lo, v_hi = _pair(op_cfg, "stroke_speed")
        o_lo, o_hi = _pair(op_cfg, "lane_overlap")
        if v_lo <= 0 or o_hi >= 1:
            raise ValueError("source.operator.stroke_speed must be positive and lane_overlap below 1")
        self.force_target = float(rng.uniform(f_lo, f_hi))
        speed = float(rng.uniform(v_lo, v_hi))
        overlap = float(rng.uniform(o_lo, o_hi))
        flip = bool(rng.random() < 0.5)
        scale, jit = float(op_cfg.time_scale), float(op_cfg.time_jitter)
        dur = lambda d: d * scale * (1 + rng.uniform(-jit, jit))
        self.info = {"operator_force_n": round(self.force_target, 4), "operator_stroke_speed": round(speed, 4),
                     "operator_lane_overlap": round(overlap, 4)}
        # Strokes run along the patch's own x axis, lanes side by side along its y axis, so the
        # path follows the patch's yaw (what the cameras must tell). The eraser cannot roll (the
        # arm has no wrist roll): its face stays square to the arm's heading, so how wide a lane it
        # wipes, and how far past its centre it reaches along a stroke, depend on that angle.
        hx, hy = 0.5 * float(patch_size[0]), 0.5 * float(patch_size[1])
        if hy > hx:  # stroke along the long side: fewer, longer strokes
            hx, hy, patch_yaw = hy, hx, patch_yaw + math.pi / 2
        along = np.array([math.cos(patch_yaw), math.sin(patch_yaw)])
        across = np.array([-along[1], along[0]])
        heading = math.atan2(patch_xy[1], patch_xy[0] - K.JOINT1_ORIGIN[0])
        face_y = np.array([-math.sin(heading), math.cos(heading)])  # the face's long side (tool y)
        face_x = np.array([math.cos(heading), math.sin(heading)])  # its short side
        reach = lambda d: ERASER_HALF[1] * abs(d @ face_y) + ERASER_HALF[2] * abs(d @ face_x)
        margin = float(op_cfg.margin)
        u_end = max(0.0, hx + margin - reach(along))
        lane_w = 2 * reach(across) * (1 - overlap)
        n_lanes = max(1, int(math.ceil((2 * hy + LANE_SLACK) / lane_w)))
        span = (n_lanes - 1) * lane_w
        vs = np.arange(n_lanes) * lane_w - span / 2
        if flip:
            vs = vs[::-1]
        centre = np.asarray(patch_xy, dtype=float)
        point = lambda u, v: centre + u * along + v * across
        noise = rng.normal(0, float(op_cfg.waypoint_noise), size=2)
        self.surface_z = ERASER_REACH  # tool height with the eraser's face on the table
        hover = self.surface_z + float(op_cfg.hover)
        safe = float(op_cfg.safe_z)
        # (end xyz, duration s, pressing?)
        segs: list[tuple[np.ndarray, float, bool]] = []
        us = (-u_end, u_end)
        p = point(us[0], vs[0]) + noise
        start = np.array([p[0], p[1], safe])
        segs.append((start, dur(1.2), False))
        segs.append((np.array([start[0], start[1], hover]), dur(0.6), False))
        segs.append((np.array([start[0], start[1], hover]), dur(1.0), True))  # press onto the table
        for i, v in enumerate(vs):
            a, b = us[i % 2], us[(i + 1) % 2]
            q = point(b, v)
            segs.append((np.array([q[0], q[1], hover]), max(MIN_STROKE_S, abs(b - a) / speed), True))
            # dwell at the stroke's end: the eraser drags on the table and the follower lags the
            # hand by millimetres, so the end marks are wiped only once it catches up
            segs.append((np.array([q[0], q[1], hover]), dur(STROKE_DWELL_S), True))
            if i + 1 < n_lanes:
                q = point(b, vs[i + 1])
                segs.append((np.array([q[0], q[1], hover]), max(MIN_LANE_CHANGE_S, 1.5 * lane_w / speed), True))
        last = segs[-1][0]
        segs.append((np.array([last[0], last[1], safe]), dur(0.6), False))
        segs.append((np.asarray(start_xyz, dtype=float), dur(1.0), False))
        self.segments = segs
        self.settle = float(op_cfg.settle)
        self.duration = self.settle + sum(d for _, d, _ in segs)
        self.hand_model = HandModel(op_cfg, hand_inertia, dt)
        self.gain = float(op_cfg.force_gain)
        self.approach_speed = float(op_cfg.approach_speed)
        self.grip = float(grip)
        self.depth = -float(op_cfg.hover)  # m below the surface the hand aims for (negative: above)
        self.push = 0.0  # N the hand pushes down with
        self.p0 = np.asarray(start_xyz, dtype=float)
        self.seg, self.seg_t0 = -1, self.settle
        self.theta_prev = np.append(ik_down(self.p0), self.grip)
        self.felt = 0.0

    def _where(self, t: float) -> tuple[np.ndarray, bool]:
        n = len(self.segments)
        while self.seg < n and t >= self.seg_t0 + (self.segments[self.seg][1] if self.seg >= 0 else 0.0):
            if self.seg >= 0:
                self.p0 = self.segments[self.seg][0]
                self.seg_t0 += self.segments[self.seg][1]
            self.seg += 1
        if not 0 <= self.seg < n:  # settling before the first segment, or done
            return self.p0, False
        end, d, pressing = self.segments[self.seg]
        s = min_jerk((t - self.seg_t0) / d)
        return self.p0 + s * (end - self.p0), pressing

    def hand(self, t: float, theta_l: np.ndarray, omega_l: np.ndarray, tau_l: np.ndarray) -> np.ndarray:
        xyz, pressing = self._where(t)
        push = np.zeros(5)
        if pressing:
            # Down onto the table at a set speed; there the hand holds the surface height and
            # pushes down with a force it corrects by what it feels (integral action), a push
            # through the leader's Jacobian, so pressing harder never pulls the eraser sideways.
            jac = tool_jacobian(np.asarray(theta_l[:4], dtype=float))  # once a tick: felt and pushed through it
            self.felt = felt_down_force(jac, tau_l)
            self.depth = min(0.0, self.depth + self.approach_speed * self.dt)
            if self.depth >= 0.0 or self.felt > 0.1 * self.force_target:
                self.push = float(np.clip(self.push + self.gain * (self.force_target - self.felt) * self.dt,
                                          0.0, PUSH_MAX_N))
            xyz = np.array([xyz[0], xyz[1], self.surface_z - self.depth])
            push[:4] = jac.T @ np.array([0.0, 0.0, -self.push])
        th = np.append(ik_down(xyz), self.grip)
        om = (th - self.theta_prev) / self.dt
        self.theta_prev = th
        return self.hand_model.torque(self.rng, th, om, theta_l, omega_l, push)
