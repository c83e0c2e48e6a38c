"""Where a Put-in-Drawer trial was lost, and why: the per-trial ``miss_log`` of ``results.json``.

A table of stage success says *that* trials fail; this says how. At camera rate, during the
rollout, it follows the tool point (the follower's forward kinematics, from its measured angles),
the handle, the object and the fingers, and keeps what decides between the failure modes:

- at the handle: the closest the tool came to the hook point behind the handle bar (the point the
  scripted operator aims at) before the drawer opened;
- at the grasp (the step the predicted gripper reference closes, after it opened for the object):
  tool - object xy, the tool's height above the object's centre, how far the object had moved since
  reset, how many fingers touched it, and which finger touched it first;
- the grip force: the follower's gripper force and the predicted leader's over the window after the
  fingers have closed (:data:`GRIP_WINDOW_S`), comparable with the demos' (:func:`grip_forces`);
- ``lost_at`` (the first stage not reached) and ``cause``: ``handle_missed`` /
  ``handle_not_pulled``, ``never_closed``, ``closed_off_target`` (aim), ``closed_too_early`` (above
  the object), ``not_held`` (closed on it, no hold), ``dropped``, ``not_over_drawer``,
  ``not_placed``, ``not_closed``.
"""

from __future__ import annotations

import numpy as np

from dabi_exp.source.sim import arm
from dabi_exp.source.sim import kinematics as K

from . import assets as A
from .stages import SimSnapshot

# s after the close command over which the grip force is averaged: the gripper's closing move
# (the operator's 0.6 s grasp segment) is under way, the lift not yet far
GRIP_WINDOW_S = (0.3, 0.8)
# tool - object xy beyond this (m), plus the object's radius, is a grasp closed off the object
AIM_TOLERANCE = 0.004
# tool above the object's centre by more than this (m) at the close command: closed too early
EARLY_CLOSE_DZ = 0.012
# tool - hook point within this (m) counts as having reached the handle
HANDLE_REACH = 0.01


def grip_closing_threshold(op_cfg) -> float:
    """The gripper reference between open and closed: crossing it downwards is a close command."""
    return 0.5 * (float(op_cfg.gripper_open) + float(op_cfg.gripper_closed))


def close_command_index(grip_ref: np.ndarray, after: int, threshold: float) -> int | None:
    """First index >= ``after`` where ``grip_ref`` crosses ``threshold`` downwards after having been
    above it (the gripper opened for the object, then closed on it); None if it never does."""
    above = np.flatnonzero(grip_ref[after:] > threshold)
    if not len(above):
        return None
    start = after + int(above[0])
    below = np.flatnonzero(grip_ref[start:] <= threshold)
    return start + int(below[0]) if len(below) else None


def grip_forces(close_index: int | None, follower_grip: np.ndarray, leader_grip: np.ndarray,
                hz: float) -> dict | None:
    """Mean follower and leader gripper force over :data:`GRIP_WINDOW_S` after the close command
    (one sample per camera period). Shared by the rollout log and the demos' figures."""
    if close_index is None:
        return None
    a = close_index + int(round(GRIP_WINDOW_S[0] * hz))
    b = close_index + int(round(GRIP_WINDOW_S[1] * hz))
    if a >= len(follower_grip):
        return None
    return {"follower_n": round(float(np.mean(follower_grip[a:b])), 4),
            "leader_n": round(float(np.mean(leader_grip[a:b])), 4)}


def hook_point(geom: A.CabinetGeometry, drawer_q: float) -> np.ndarray:
    """Where the scripted operator puts the tool to hook the handle (between bar and panel)."""
    return np.array([geom.front_x - geom.panel_thick - geom.handle_gap / 2 - drawer_q, geom.center_y,
                     geom.handle_z - 0.012])


class MissLog:
    """Follows one rollout (``observe`` once per camera step) and says where it was lost."""

    def __init__(self, scene, op_cfg, camera_hz: float, object_xy):
        self.scene, self.hz = scene, float(camera_hz)
        self.threshold = grip_closing_threshold(op_cfg)
        self.radius = float(A.object_radius(scene.object_name))
        self.object_xy0 = np.asarray(object_xy, dtype=float)
        self.rows: list[tuple] = []  # per step: tool xyz, object xyz, fingers, grip ref, forces
        self.handle_best: tuple[float, np.ndarray, float] | None = None  # distance, tool - hook, t
        self.open_index: int | None = None
        self.first_touch: tuple[str, int] | None = None

    def observe(self, t: float, snap: SimSnapshot, follower_state: np.ndarray, leader_ref: np.ndarray,
                opened: bool) -> None:
        tool = K.forward_kinematics(np.asarray(follower_state[:4], dtype=float))
        obj = np.asarray(snap.object_pos, dtype=float)
        i = len(self.rows)
        self.rows.append((tool, obj, int(snap.finger_contacts), float(leader_ref[4]),
                          float(follower_state[14]), float(leader_ref[14])))
        if self.open_index is None:
            d = tool - hook_point(self.scene.geom, snap.drawer_q)
            dist = float(np.linalg.norm(d))
            if self.handle_best is None or dist < self.handle_best[0]:
                self.handle_best = (dist, d, t)
            if opened:
                self.open_index = i
        if self.first_touch is None and snap.finger_contacts > 0:
            left, right = (self.scene._touching(self.scene.arm, self.scene.object, link_a=j)
                           for j in arm.FINGER_JOINTS)
            self.first_touch = ("both" if left and right else "finger_l" if left else "finger_r", i)

    def result(self, stages: dict[str, bool]) -> dict:
        out: dict = {}
        if self.handle_best is not None:
            dist, d, t = self.handle_best
            out["handle"] = {"closest_tool_hook_m": round(dist, 4), "tool_minus_hook_m": _r(d), "at_s": round(t, 2)}
        grasp = self._grasp()
        if grasp is not None:
            out["grasp"] = grasp
        if self.first_touch is not None:
            out["first_touch"] = {"finger": self.first_touch[0], "at_s": round(self.first_touch[1] / self.hz, 2)}
        lost = next((s for s, ok in stages.items() if not ok), None)
        out["lost_at"] = lost
        out["cause"] = self._cause(lost, grasp)
        return out

    def _grasp(self) -> dict | None:
        if self.open_index is None or not self.rows:
            return None
        grip_ref = np.array([r[3] for r in self.rows])
        k = close_command_index(grip_ref, self.open_index, self.threshold)
        if k is None:
            return {"closed": False}
        tool, obj, fingers = self.rows[k][0], self.rows[k][1], self.rows[k][2]
        err = tool[:2] - obj[:2]
        forces = grip_forces(k, np.array([r[4] for r in self.rows]), np.array([r[5] for r in self.rows]), self.hz)
        return {"closed": True, "at_s": round(k / self.hz, 2), "tool_minus_object_xy_m": _r(err),
                "xy_error_m": round(float(np.linalg.norm(err)), 4),
                "tool_above_object_m": round(float(tool[2] - obj[2]), 4),
                "object_moved_m": round(float(np.linalg.norm(obj[:2] - self.object_xy0)), 4),
                "fingers_on_object": fingers, "object_radius_m": round(self.radius, 4),
                **({"grip_force": forces} if forces else {})}

    def _cause(self, lost: str | None, grasp: dict | None) -> str | None:
        if lost is None:
            return None
        if lost == "open":
            reached = self.handle_best is not None and self.handle_best[0] <= HANDLE_REACH
            return "handle_not_pulled" if reached else "handle_missed"
        if lost == "pick":
            if not grasp or not grasp.get("closed"):
                return "never_closed"
            if grasp["xy_error_m"] > self.radius + AIM_TOLERANCE:
                return "closed_off_target"
            if grasp["tool_above_object_m"] > EARLY_CLOSE_DZ:
                return "closed_too_early"
            return "not_held"
        if lost == "move":
            held_last = self.rows[-1][2] >= 2 if self.rows else False
            return "not_over_drawer" if held_last else "dropped"
        return {"place": "not_placed", "close": "not_closed"}.get(lost, f"lost_at_{lost}")


def _r(v) -> list[float]:
    return [round(float(x), 4) for x in v]
