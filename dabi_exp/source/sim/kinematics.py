"""OpenMANIPULATOR-X-like kinematics (docs/design.md §5), pure numpy.

Numbers are ROBOTIS's published link offsets for the OpenMANIPULATOR-X (metres, in the frame of
the previous link at zero angles; x forward, z up). joint1 turns about z, joints 2-4 about y; a
positive y rotation tips the arm forward/down. The gripper is two prismatic fingers mirrored
about the tool axis; its "angle" in the 15-dim vector is one finger's travel in metres.
"""

from __future__ import annotations

import math

import numpy as np

# Joint origins (parent-frame offsets) and the tool point past joint4.
JOINT1_ORIGIN = np.array([0.012, 0.0, 0.017])
JOINT2_ORIGIN = np.array([0.0, 0.0, 0.0595])
JOINT3_ORIGIN = np.array([0.024, 0.0, 0.128])
JOINT4_ORIGIN = np.array([0.124, 0.0, 0.0])
TOOL_OFFSET = np.array([0.126, 0.0, 0.0])
FINGER_ORIGIN_X = 0.0817
FINGER_ORIGIN_Y = 0.021  # +y finger, the other at -y

# Limits: 4 arm joints (rad) and the gripper finger travel (m).
ARM_LOWER = np.array([-0.9 * math.pi, -0.57 * math.pi, -0.3 * math.pi, -0.57 * math.pi])
ARM_UPPER = np.array([0.9 * math.pi, 0.5 * math.pi, 0.44 * math.pi, 0.65 * math.pi])
GRIPPER_LOWER, GRIPPER_UPPER = -0.010, 0.019
LOWER = np.append(ARM_LOWER, GRIPPER_LOWER)
UPPER = np.append(ARM_UPPER, GRIPPER_UPPER)

# Link masses (kg): base link1, link2..link5 (link5 carries the gripper), as published.
LINK_MASSES = (0.079, 0.098, 0.139, 0.133, 0.143)

# Planar (radial r, height z) chain used by IK: joint2 position relative to the base, upper arm.
_J2_R = JOINT1_ORIGIN[0]
_J2_Z = JOINT1_ORIGIN[2] + JOINT2_ORIGIN[2]
_L1 = float(np.hypot(JOINT3_ORIGIN[0], JOINT3_ORIGIN[2]))
_A1 = float(math.atan2(JOINT3_ORIGIN[2], JOINT3_ORIGIN[0]))  # upper-arm elevation at j2 = 0
_L2 = float(JOINT4_ORIGIN[0])
_LT = float(TOOL_OFFSET[0])


def _rz(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def _ry(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def link_frames(q) -> list[tuple[np.ndarray, np.ndarray]]:
    """World-in-base frames (position, rotation) of joint1..joint4 and the tool point."""
    q = np.asarray(q, dtype=float)
    frames = []
    p, r = JOINT1_ORIGIN.copy(), _rz(q[0])
    frames.append((p.copy(), r.copy()))
    for origin, angle in ((JOINT2_ORIGIN, q[1]), (JOINT3_ORIGIN, q[2]), (JOINT4_ORIGIN, q[3])):
        p = p + r @ origin
        r = r @ _ry(angle)
        frames.append((p.copy(), r.copy()))
    frames.append((p + r @ TOOL_OFFSET, r.copy()))
    return frames


def forward_kinematics(q) -> np.ndarray:
    """Tool-point position (base frame, metres) for arm angles ``q[:4]``."""
    return link_frames(q)[-1][0]


def tool_pitch(q) -> float:
    """Tool axis angle below the horizontal (rad): j2 + j3 + j4."""
    return float(q[1] + q[2] + q[3])


def inverse_kinematics(target, pitch: float, elbow_up: bool = True) -> np.ndarray:
    """Analytic IK: arm angles putting the tool point at ``target`` with the tool axis ``pitch``
    rad below horizontal (pi/2 = pointing straight down). Raises ValueError when unreachable
    or outside the joint limits."""
    x, y, z = (float(v) for v in target)
    q1 = math.atan2(y, x - JOINT1_ORIGIN[0]) if math.hypot(x - JOINT1_ORIGIN[0], y) > 1e-9 else 0.0
    r = math.hypot(x - JOINT1_ORIGIN[0], y) - (_J2_R - JOINT1_ORIGIN[0])
    # Wrist (joint4) in the arm plane, relative to joint2.
    wr = r - _LT * math.cos(pitch)
    wz = z + _LT * math.sin(pitch) - _J2_Z
    d = math.hypot(wr, wz)
    if d > _L1 + _L2 - 1e-6 or d < abs(_L1 - _L2) + 1e-6:
        raise ValueError(f"inverse_kinematics: target {target} pitch {pitch:.3f} out of reach")
    cos_in = (_L1**2 + _L2**2 - d**2) / (2 * _L1 * _L2)  # interior angle at the elbow
    inner = math.acos(max(-1.0, min(1.0, cos_in)))
    alpha = math.acos(max(-1.0, min(1.0, (_L1**2 + d**2 - _L2**2) / (2 * _L1 * d))))
    base = math.atan2(wz, wr)
    e1 = base + alpha if elbow_up else base - alpha  # upper-arm elevation
    e2 = e1 - (math.pi - inner) if elbow_up else e1 + (math.pi - inner)  # forearm elevation
    q2 = _A1 - e1
    q3 = -e2 - q2
    q4 = pitch - q2 - q3
    q = np.array([q1, q2, q3, q4])
    if np.any(q < ARM_LOWER - 1e-9) or np.any(q > ARM_UPPER + 1e-9):
        raise ValueError(f"inverse_kinematics: solution {np.round(q, 3)} outside joint limits")
    return q
