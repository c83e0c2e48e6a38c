"""Four-channel bilateral control at the robot rate (docs/design.md §5).

Per joint (4 arm joints + the gripper, a 5-vector per side):

* velocity ``ω̂``: backward difference of the encoder angle through a first-order low-pass
  (cut-off ``velocity_cutoff`` rad/s);
* disturbance observer (DOB): ``τ̂_dis = g/(s+g)·(τ_cmd + J_n g ω̂) − J_n g ω̂`` — everything the
  motor spends beyond the nominal inertia ``J_n θ̈`` (gravity, friction, coupling, load); it is
  fed back so each joint behaves like the nominal inertia;
* reaction-force observer (RFOB): the same estimate with its own cut-off, minus the modelled
  gravity/friction, i.e. the torque the joint exerts on what it touches (``τ^res``);
* four-channel law (acceleration-level, as in Sakaino/Kobayashi's bilateral control)::

      τ_ref_l = J_n/2·[Kp(θ_f−θ_l) + Kd(ω̂_f−ω̂_l)] − Kf/2·(τ^res_l + τ^res_f)
      τ_ref_f = J_n/2·[Kp(θ_l−θ_f) + Kd(ω̂_l−ω̂_f)] − Kf/2·(τ^res_l + τ^res_f)
      τ_cmd   = τ_ref + τ̂_dis    (saturated at the actuator limit)

  The differential mode drives θ_l − θ_f → 0, the common mode τ^res_l + τ^res_f → 0.

Recorded torque (Bi-ACT style): each side's RFOB reaction-torque estimate ``τ^res`` — the torque
the arm applies to its surroundings (operator's hand for the leader, the scene for the follower),
gravity removed. With this sign convention a follower pushing on an obstacle records +τ and the
leader, pushed by the operator's hand, records −τ, so action-reaction reads τ_l + τ_f ≈ 0.
The gripper channel is in metres / m/s / N (one finger's travel; both fingers are mirrored).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass
class ControlParams:
    """Gains per channel (5-vectors) and observer cut-offs (rad/s); see conf/source/sim.yaml."""

    dt: float
    kp: np.ndarray  # 1/s^2
    kd: np.ndarray  # 1/s
    kf: np.ndarray  # dimensionless force gain
    nominal_inertia: np.ndarray  # kg m^2 (arm) / kg (gripper)
    torque_limit: np.ndarray  # N m / N
    velocity_cutoff: float
    dob_cutoff: float
    rfob_cutoff: float
    encoder_counts: int = 0  # counts/rev of the arm encoders; 0 = ideal

    @classmethod
    def from_cfg(cls, control, robot_hz: float) -> ControlParams:
        vec = lambda k: np.asarray(control[k], dtype=float).reshape(5)
        params = cls(1.0 / float(robot_hz), vec("kp"), vec("kd"), vec("kf"), vec("nominal_inertia"),
                     vec("torque_limit"), float(control["velocity_cutoff"]), float(control["dob_cutoff"]),
                     float(control["rfob_cutoff"]), int(control.get("encoder_counts", 0)))
        for name in ("velocity_cutoff", "dob_cutoff", "rfob_cutoff"):
            g = getattr(params, name)
            if not 0 < g * params.dt < 1:
                raise ValueError(f"source.control.{name}={g}: need 0 < cut-off·dt < 1 (dt={params.dt})")
        for name in ("kp", "kd", "nominal_inertia", "torque_limit"):
            if np.any(getattr(params, name) <= 0):
                raise ValueError(f"source.control.{name} must be positive, got {getattr(params, name)}")
        return params


def encoder(theta: np.ndarray, counts_per_rev: int) -> np.ndarray:
    """Encoder reading of the 5 channels: arm angles quantised to ``counts_per_rev`` (XM430:
    4096/rev); the gripper's finger travel passes through. ``counts_per_rev <= 0``: ideal."""
    if counts_per_rev <= 0:
        return np.asarray(theta, dtype=float)
    q = 2 * np.pi / counts_per_rev
    out = np.array(theta, dtype=float)
    out[:4] = np.round(out[:4] / q) * q
    return out


class JointObserver:
    """Velocity filter + DOB + RFOB for one side's 5 channels (discrete, forward Euler)."""

    def __init__(self, p: ControlParams, theta0: np.ndarray):
        self.p = p
        self.theta_prev = np.array(theta0, dtype=float)
        self.omega = np.zeros(5)
        self._dob = np.zeros(5)  # low-pass state of (τ_cmd + J g ω)
        self._rfob = np.zeros(5)
        self.tau_dis = np.zeros(5)
        self.tau_res = np.zeros(5)

    def reset_bias(self, tau_cmd: np.ndarray, known: np.ndarray) -> None:
        """Start the observers at rest under ``tau_cmd`` (no transient at t = 0)."""
        jn = self.p.nominal_inertia
        self._dob = tau_cmd + jn * self.p.dob_cutoff * self.omega
        self._rfob = tau_cmd - known + jn * self.p.rfob_cutoff * self.omega
        self.tau_dis = tau_cmd.copy()
        self.tau_res = tau_cmd - known

    def update(self, theta: np.ndarray, tau_cmd_prev: np.ndarray, known: np.ndarray) -> None:
        """New encoder reading ``theta``; ``tau_cmd_prev`` drove the last interval; ``known`` =
        modelled torque (gravity for the follower, viscous friction for the leader model)."""
        p, jn = self.p, self.p.nominal_inertia
        gv = p.velocity_cutoff * p.dt
        self.omega += gv * ((theta - self.theta_prev) / p.dt - self.omega)
        self.theta_prev = np.array(theta, dtype=float)
        gd, gr = p.dob_cutoff, p.rfob_cutoff
        self._dob += gd * p.dt * (tau_cmd_prev + jn * gd * self.omega - self._dob)
        self.tau_dis = self._dob - jn * gd * self.omega
        self._rfob += gr * p.dt * (tau_cmd_prev - known + jn * gr * self.omega - self._rfob)
        self.tau_res = self._rfob - jn * gr * self.omega


def bilateral_refs(p: ControlParams, th_l, om_l, tau_l, th_f, om_f, tau_f) -> tuple[np.ndarray, np.ndarray]:
    """Four-channel reference torques (leader, follower), before DOB compensation."""
    jn = p.nominal_inertia
    pos = 0.5 * jn * (p.kp * (th_f - th_l) + p.kd * (om_f - om_l))
    force = 0.5 * p.kf * (tau_l + tau_f)
    return pos - force, -pos - force


def follower_ref(p: ControlParams, th_ref, om_ref, tau_ref, th_f, om_f, tau_f) -> np.ndarray:
    """Follower's law with a given leader (θ, ω, τ) reference — the Bi-ACT rollout case."""
    return bilateral_refs(p, th_ref, om_ref, tau_ref, th_f, om_f, tau_f)[1]


class LeaderModel:
    """The leader arm as independent per-channel inertia + viscous damping, gravity compensated,
    with stiff virtual walls at the joint limits; integrated with semi-implicit Euler."""

    def __init__(self, inertia, damping, lower, upper, theta0, dt: float, wall_omega: float = 300.0):
        self.j = np.asarray(inertia, dtype=float)
        self.b = np.asarray(damping, dtype=float)
        self.lower, self.upper = np.asarray(lower, float), np.asarray(upper, float)
        self.theta = np.array(theta0, dtype=float)
        self.omega = np.zeros(5)
        self.dt = dt
        self.k_wall = self.j * wall_omega**2  # same natural frequency (rad/s) on each channel

    def step(self, tau_motor: np.ndarray, tau_hand: np.ndarray) -> None:
        wall = np.where(self.theta < self.lower, self.k_wall * (self.lower - self.theta), 0.0)
        wall += np.where(self.theta > self.upper, self.k_wall * (self.upper - self.theta), 0.0)
        acc = (tau_motor + tau_hand + wall - self.b * self.omega) / self.j
        self.omega = self.omega + acc * self.dt
        self.theta = self.theta + self.omega * self.dt
