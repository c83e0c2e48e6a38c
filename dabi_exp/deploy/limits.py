"""Joint and rate limits on the commands a robot accepts: the last line of defence between a
policy and the motors, checked on the robot's side so that no server (or network) fault can move
the arm past them. A refused command is never applied: the robot holds instead.

Channels are the 15-vector's ``[angle x J, velocity x J, torque x J]``. Every limit is optional
(None = unchecked) and is a scalar (every joint) or a list of J values.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


def _per_joint(value, n: int, key: str) -> np.ndarray | None:
    if value is None:
        return None
    try:
        arr = np.asarray(list(value) if hasattr(value, "__len__") and not isinstance(value, str)
                         else [float(value)] * n, dtype=np.float64)
    except (TypeError, ValueError):
        arr = None
    if arr is None or arr.shape != (n,) or not np.all(np.isfinite(arr)):
        raise ValueError(f"{key} must be a number or a list of {n} numbers, got {value!r}")
    return arr


@dataclass(frozen=True)
class CommandLimits:
    n_joints: int = 5
    angle_lower: np.ndarray | None = None  # rad (m for a gripper channel)
    angle_upper: np.ndarray | None = None
    max_angle_step: np.ndarray | None = None  # largest change of an angle from one command to the next
    max_velocity: np.ndarray | None = None  # |velocity channel|
    max_torque: np.ndarray | None = None  # |torque channel|

    @classmethod
    def from_cfg(cls, cfg, n_joints: int = 5, key: str = "limits") -> CommandLimits | None:
        """``cfg`` a mapping with any of the field names; None -> no limits (only NaN is refused)."""
        if cfg is None:
            return None
        known = {"angle_lower", "angle_upper", "max_angle_step", "max_velocity", "max_torque"}
        unknown = sorted(set(cfg) - known)
        if unknown:
            raise ValueError(f"{key}: unknown key(s) {unknown}; known: {sorted(known)}")
        vals = {k: _per_joint(cfg.get(k), n_joints, f"{key}.{k}") for k in known}
        for k in ("max_angle_step", "max_velocity", "max_torque"):
            if vals[k] is not None and np.any(vals[k] <= 0):
                raise ValueError(f"{key}.{k} must be positive, got {cfg.get(k)!r}")
        if vals["angle_lower"] is not None and vals["angle_upper"] is not None \
                and np.any(vals["angle_lower"] >= vals["angle_upper"]):
            raise ValueError(f"{key}: angle_lower must be below angle_upper for every joint")
        return cls(n_joints, **vals)

    def violation(self, command: np.ndarray, previous: np.ndarray | None) -> str | None:
        """Why ``command`` is refused (naming the channel and joint), or None when it is within limits."""
        c = np.asarray(command, dtype=np.float64)
        j = self.n_joints
        if c.shape != (3 * j,):
            return f"command: shape {list(c.shape)}, expected [{3 * j}]"
        bad = np.flatnonzero(~np.isfinite(c))
        if bad.size:
            return f"command[{int(bad[0])}]: not finite ({c[bad[0]]})"
        angle, velocity, torque = c[:j], c[j:2 * j], c[2 * j:]
        checks = [("angle", angle < self.angle_lower if self.angle_lower is not None else None, self.angle_lower,
                   "below its lower limit"),
                  ("angle", angle > self.angle_upper if self.angle_upper is not None else None, self.angle_upper,
                   "above its upper limit"),
                  ("velocity", np.abs(velocity) > self.max_velocity if self.max_velocity is not None else None,
                   self.max_velocity, "past max_velocity"),
                  ("torque", np.abs(torque) > self.max_torque if self.max_torque is not None else None,
                   self.max_torque, "past max_torque")]
        values = {"angle": angle, "velocity": velocity, "torque": torque}
        for name, over, limit, what in checks:
            if over is not None and np.any(over):
                i = int(np.argmax(over))
                return f"command.{name}[{i}] = {values[name][i]:.4g} is {what} ({limit[i]:.4g})"
        if self.max_angle_step is not None and previous is not None:
            step = np.abs(angle - np.asarray(previous, dtype=np.float64)[:j])
            over = step > self.max_angle_step
            if np.any(over):
                i = int(np.argmax(over))
                return (f"command.angle[{i}] moves {step[i]:.4g} in one period, past max_angle_step "
                        f"({self.max_angle_step[i]:.4g})")
        return None
