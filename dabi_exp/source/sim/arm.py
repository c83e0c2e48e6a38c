"""The follower arm every sim task shares, built from primitive shapes: its URDF (text written once
per content to a cache dir), the joint and link indices pybullet gives it, and the table it stands
on. The robot base sits at the world origin on the table top (z = 0), x forward; metres."""

from __future__ import annotations

import hashlib
import math
import os
import tempfile
from pathlib import Path

import pybullet as p

from dabi_exp.util.atomic_io import atomic_write_text

from . import kinematics as K

# ---------------------------------------------------------------------------------------------
# Arm
# ---------------------------------------------------------------------------------------------

FINGER_MASS = 0.02  # kg each; ROBOTIS lists ~1 g, too light for a stable 1 ms contact solve
FINGER_LENGTH = 0.0533  # fingertip ends 4 mm past the tool point (x = 0.130 in link5)
FINGER_START = 0.0767
FINGER_THICK_Y = 0.006  # closing direction
FINGER_THICK_Z = 0.014  # fits the 28 mm gap behind the drawer handle


def _box_inertia(m: float, sx: float, sy: float, sz: float) -> tuple[float, float, float]:
    return (m * (sy**2 + sz**2) / 12, m * (sx**2 + sz**2) / 12, m * (sx**2 + sy**2) / 12)


def _link(name, mass, size, xyz, rpy=(0, 0, 0), rgba=(0.2, 0.2, 0.2, 1)) -> str:
    ixx, iyy, izz = _box_inertia(mass, *size)
    o = f'<origin xyz="{xyz[0]} {xyz[1]} {xyz[2]}" rpy="{rpy[0]} {rpy[1]} {rpy[2]}"/>'
    box = f'<geometry><box size="{size[0]} {size[1]} {size[2]}"/></geometry>'
    return (
        f'<link name="{name}"><inertial>{o}<mass value="{mass}"/>'
        f'<inertia ixx="{ixx:.3e}" ixy="0" ixz="0" iyy="{iyy:.3e}" iyz="0" izz="{izz:.3e}"/>'
        f"</inertial><visual>{o}{box}<material name=\"m_{name}\"><color rgba=\"{' '.join(map(str, rgba))}\"/>"
        f"</material></visual><collision>{o}{box}</collision></link>"
    )


def _joint(name, kind, parent, child, xyz, axis, lower, upper, effort, velocity) -> str:
    return (
        f'<joint name="{name}" type="{kind}"><parent link="{parent}"/><child link="{child}"/>'
        f'<origin xyz="{xyz[0]} {xyz[1]} {xyz[2]}" rpy="0 0 0"/><axis xyz="{axis[0]} {axis[1]} {axis[2]}"/>'
        f'<limit lower="{lower}" upper="{upper}" effort="{effort}" velocity="{velocity}"/>'
        f'<dynamics damping="0" friction="0"/></joint>'
    )


def arm_urdf() -> str:
    """URDF text of the OpenMANIPULATOR-X-like arm (offsets, limits and masses from ROBOTIS's published OpenMANIPULATOR-X kinematics)."""
    m1, m2, m3, m4, m5 = K.LINK_MASSES
    white, grey, dark = (0.9, 0.9, 0.92, 1), (0.55, 0.55, 0.6, 1), (0.15, 0.15, 0.18, 1)
    j3 = K.JOINT3_ORIGIN
    upper_len = math.hypot(j3[0], j3[2])
    upper_pitch = math.atan2(j3[0], j3[2])
    fx = FINGER_START + FINGER_LENGTH / 2 - K.FINGER_ORIGIN_X
    parts = [
        '<?xml version="1.0"?><robot name="open_manipulator_x_like">',
        _link("link1", m1, (0.06, 0.05, 0.017), (0.012, 0, 0.0085), rgba=dark),
        _link("link2", m2, (0.03, 0.03, 0.0595), (0, 0, 0.02975), rgba=white),
        _link("link3", m3, (0.026, 0.026, upper_len), (j3[0] / 2, 0, j3[2] / 2), (0, upper_pitch, 0), white),
        _link("link4", m4, (0.124, 0.024, 0.024), (0.062, 0, 0), rgba=white),
        _link("link5", m5, (0.072, 0.06, 0.026), (0.036, 0, 0), rgba=grey),
        _link("finger_l", FINGER_MASS, (FINGER_LENGTH, FINGER_THICK_Y, FINGER_THICK_Z), (fx, 0, 0), rgba=dark),
        _link("finger_r", FINGER_MASS, (FINGER_LENGTH, FINGER_THICK_Y, FINGER_THICK_Z), (fx, 0, 0), rgba=dark),
        # massless frame at the tool point (a link without inertial data would get 1 kg)
        ('<link name="tool"><inertial><mass value="1e-5"/><inertia ixx="1e-9" ixy="0" ixz="0" '
         'iyy="1e-9" iyz="0" izz="1e-9"/></inertial></link>'),
    ]
    lo, hi = K.ARM_LOWER, K.ARM_UPPER
    parts += [
        _joint("joint1", "revolute", "link1", "link2", K.JOINT1_ORIGIN, (0, 0, 1), lo[0], hi[0], 4.1, 4.8),
        _joint("joint2", "revolute", "link2", "link3", K.JOINT2_ORIGIN, (0, 1, 0), lo[1], hi[1], 4.1, 4.8),
        _joint("joint3", "revolute", "link3", "link4", K.JOINT3_ORIGIN, (0, 1, 0), lo[2], hi[2], 4.1, 4.8),
        _joint("joint4", "revolute", "link4", "link5", K.JOINT4_ORIGIN, (0, 1, 0), lo[3], hi[3], 4.1, 4.8),
        _joint("gripper", "prismatic", "link5", "finger_l", (K.FINGER_ORIGIN_X, K.FINGER_ORIGIN_Y, 0),
               (0, 1, 0), K.GRIPPER_LOWER, K.GRIPPER_UPPER, 20, 1),
        _joint("gripper_sub", "prismatic", "link5", "finger_r", (K.FINGER_ORIGIN_X, -K.FINGER_ORIGIN_Y, 0),
               (0, -1, 0), K.GRIPPER_LOWER, K.GRIPPER_UPPER, 20, 1),
        ('<joint name="tool_fixed" type="fixed"><parent link="link5"/><child link="tool"/>'
         f'<origin xyz="{K.TOOL_OFFSET[0]} 0 0" rpy="0 0 0"/></joint>'),
        "</robot>",
    ]
    return "".join(parts)


def arm_urdf_path() -> str:
    """Write the arm URDF once per content into a cache dir (atomic rename), return its path."""
    text = arm_urdf()
    digest = hashlib.sha1(text.encode()).hexdigest()[:12]
    folder = Path(os.environ.get("DABI_SIM_ASSETS", Path(tempfile.gettempdir()) / "dabi_sim_assets"))
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / f"omx_{digest}.urdf"
    if not path.exists():
        atomic_write_text(path, text)
    return str(path)


# Link indices in the loaded arm (pybullet numbers joints in URDF order).
ARM_JOINTS = (0, 1, 2, 3)
FINGER_JOINTS = (4, 5)
LINK5 = 3
TOOL_LINK = 6


def create_table(client: int, friction: float) -> int:
    col = p.createCollisionShape(p.GEOM_BOX, halfExtents=[0.35, 0.4, 0.01], physicsClientId=client)
    vis = p.createVisualShape(p.GEOM_BOX, halfExtents=[0.35, 0.4, 0.01], rgbaColor=[0.72, 0.56, 0.38, 1],
                              physicsClientId=client)
    body = p.createMultiBody(0, col, vis, basePosition=[0.15, 0.0, -0.01], physicsClientId=client)
    p.changeDynamics(body, -1, lateralFriction=friction, restitution=0.3, physicsClientId=client)
    return body
