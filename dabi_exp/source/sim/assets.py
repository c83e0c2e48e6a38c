"""Scene assets built from primitive shapes: the arm (URDF text written to a cache dir), table,
cabinet with a drawer, and the Table I objects (``createMultiBody``).

All geometry is in metres. The robot base sits at the world origin on the table top (z = 0), x
forward. The cabinet stands ahead of the robot; its drawer slides towards the robot (-x).
"""

from __future__ import annotations

import hashlib
import math
import os
import tempfile
from dataclasses import dataclass
from pathlib import Path

import pybullet as p

from dabi_exp.util.atomic_io import atomic_write_text
from dabi_exp.tasks.put_in_drawer.objects import OBJECTS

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


# ---------------------------------------------------------------------------------------------
# Table, cabinet, drawer
# ---------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class CabinetGeometry:
    """Cabinet frame: origin at the front-bottom-centre of the shell, x into the cabinet."""

    front_x: float = 0.215  # world x of the shell's front face (drawer closed: panel just in front)
    center_y: float = 0.0  # world y of the cabinet's centre line (the drawer and handle are centred on it)
    depth: float = 0.14
    width: float = 0.16
    height: float = 0.08
    wall: float = 0.008
    # drawer (in the cabinet frame when shut)
    floor_z: float = 0.015  # top of the drawer floor
    wall_top_z: float = 0.055  # top of the drawer's side walls
    inner_x: tuple[float, float] = (0.006, 0.119)
    inner_half_y: float = 0.064
    panel_thick: float = 0.008
    handle_gap: float = 0.028  # between the panel and the handle bar (room for the fingers)
    handle_z: float = 0.045
    travel: float = 0.12  # drawer joint limit (m)


def _box(half, rgba, pos, client, collide=True):
    vis = p.createVisualShape(p.GEOM_BOX, halfExtents=half, rgbaColor=rgba, physicsClientId=client)
    col = p.createCollisionShape(p.GEOM_BOX, halfExtents=half, physicsClientId=client) if collide else -1
    return col, vis, pos


def _span(a, b):
    """(half extent, centre) of the interval [a, b]."""
    return (b - a) / 2, (a + b) / 2


def _compound(boxes, client):
    """Boxes given as (lo_xyz, hi_xyz, rgba) -> (collision id, visual id) compound shapes."""
    halves, centres, colours = [], [], []
    for lo, hi, rgba in boxes:
        hc = [_span(lo[i], hi[i]) for i in range(3)]
        halves.append([h for h, _ in hc])
        centres.append([c for _, c in hc])
        colours.append(rgba)
    col = p.createCollisionShapeArray([p.GEOM_BOX] * len(boxes), halfExtents=halves,
                                      collisionFramePositions=centres, physicsClientId=client)
    vis = p.createVisualShapeArray([p.GEOM_BOX] * len(boxes), halfExtents=halves,
                                   visualFramePositions=centres, rgbaColors=colours, physicsClientId=client)
    return col, vis


def create_table(client: int, friction: float) -> int:
    col = p.createCollisionShape(p.GEOM_BOX, halfExtents=[0.35, 0.4, 0.01], physicsClientId=client)
    vis = p.createVisualShape(p.GEOM_BOX, halfExtents=[0.35, 0.4, 0.01], rgbaColor=[0.72, 0.56, 0.38, 1],
                              physicsClientId=client)
    body = p.createMultiBody(0, col, vis, basePosition=[0.15, 0.0, -0.01], physicsClientId=client)
    p.changeDynamics(body, -1, lateralFriction=friction, restitution=0.3, physicsClientId=client)
    return body


def create_cabinet(client: int, g: CabinetGeometry, drawer_mass: float, friction: float) -> int:
    """Fixed shell (base) + drawer (link 0, prismatic joint along -x: q > 0 opens)."""
    d, w, h, t = g.depth, g.width / 2, g.height, g.wall
    shell_c = (0.85, 0.85, 0.8, 1)
    shell = [
        ((0, -w, 0), (d, w, t), shell_c),  # bottom
        ((0, -w, h - t), (d, w, h), shell_c),  # top
        ((0, -w, t), (d, -w + t, h - t), shell_c),  # sides
        ((0, w - t, t), (d, w, h - t), shell_c),
        ((d - t, -w, t), (d, w, h - t), shell_c),  # back
    ]
    dc, hc = (0.35, 0.55, 0.8, 1), (0.75, 0.75, 0.78, 1)
    x0, x1 = 0.0, g.inner_x[1] + 0.006
    iy, f = g.inner_half_y, g.floor_z
    px = -g.panel_thick
    bar_x1 = px - g.handle_gap
    drawer = [
        ((px, -w, t + 0.001), (0, w, h - t - 0.001), dc),  # front panel
        ((x0, -iy - 0.006, f - 0.006), (x1, iy + 0.006, f), dc),  # floor
        ((x0, -iy - 0.006, f), (x1, -iy, g.wall_top_z), dc),  # side walls
        ((x0, iy, f), (x1, iy + 0.006, g.wall_top_z), dc),
        ((x1 - 0.006, -iy, f), (x1, iy, g.wall_top_z), dc),  # back wall
        ((bar_x1 - 0.01, -0.035, g.handle_z - 0.005), (bar_x1, 0.035, g.handle_z + 0.005), hc),  # bar
        ((bar_x1 - 0.01, 0.029, g.handle_z - 0.005), (px, 0.035, g.handle_z + 0.005), hc),  # standoffs
        ((bar_x1 - 0.01, -0.035, g.handle_z - 0.005), (px, -0.029, g.handle_z + 0.005), hc),
    ]
    scol, svis = _compound(shell, client)
    dcol, dvis = _compound(drawer, client)
    body = p.createMultiBody(
        baseMass=0, baseCollisionShapeIndex=scol, baseVisualShapeIndex=svis,
        basePosition=[g.front_x, g.center_y, 0],
        linkMasses=[drawer_mass], linkCollisionShapeIndices=[dcol], linkVisualShapeIndices=[dvis],
        linkPositions=[[0, 0, 0]], linkOrientations=[[0, 0, 0, 1]],
        linkInertialFramePositions=[[0.06, 0, 0.03]], linkInertialFrameOrientations=[[0, 0, 0, 1]],
        linkParentIndices=[0], linkJointTypes=[p.JOINT_PRISMATIC], linkJointAxis=[[-1, 0, 0]],
        physicsClientId=client,
    )
    p.changeDynamics(body, 0, jointLowerLimit=0.0, jointUpperLimit=g.travel, lateralFriction=friction,
                     restitution=0.1, physicsClientId=client)
    p.changeDynamics(body, -1, lateralFriction=friction, restitution=0.1, physicsClientId=client)
    return body


# ---------------------------------------------------------------------------------------------
# Objects of Table I
# ---------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class ObjectLook:
    shape: str  # "sphere" | "cylinder"
    height: float  # m (cylinders; spheres use the diameter)
    rgba: tuple[float, float, float, float]
    friction: float
    restitution: float
    rolling: float  # rolling friction (balls stop rolling on the table)


# Size from Table I is the diameter. Heights of the cylinders are plausible guesses for a
# bottle cap, an eye-cream jar and a glue jar (Table I does not give them).
LOOKS: dict[str, ObjectLook] = {
    "foam_ball": ObjectLook("sphere", 0.0, (1.0, 0.85, 0.2, 1), 1.2, 0.2, 0.002),
    "red_bouncy": ObjectLook("sphere", 0.0, (0.9, 0.1, 0.1, 1), 1.0, 0.8, 0.001),
    "pink_bouncy": ObjectLook("sphere", 0.0, (1.0, 0.45, 0.7, 1), 1.0, 0.8, 0.001),
    "black_bouncy": ObjectLook("sphere", 0.0, (0.08, 0.08, 0.08, 1), 1.0, 0.8, 0.001),
    "table_tennis": ObjectLook("sphere", 0.0, (0.98, 0.98, 0.95, 1), 0.6, 0.85, 0.001),
    "bottle_cap": ObjectLook("cylinder", 0.016, (0.1, 0.4, 0.95, 1), 0.8, 0.3, 0.0),
    "eye_cream": ObjectLook("cylinder", 0.035, (0.95, 0.93, 0.88, 1), 0.8, 0.2, 0.0),
    "glue_jar": ObjectLook("cylinder", 0.05, (0.95, 0.6, 0.1, 1), 0.9, 0.2, 0.0),
}


def object_half_height(name: str) -> float:
    spec, look = OBJECTS[name], LOOKS[name]
    return spec.size_mm / 2000 if look.shape == "sphere" else look.height / 2


def object_radius(name: str) -> float:
    return OBJECTS[name].size_mm / 2000


def create_object(client: int, name: str, position, yaw: float = 0.0) -> int:
    spec, look = OBJECTS[name], LOOKS[name]
    r = object_radius(name)
    if look.shape == "sphere":
        col = p.createCollisionShape(p.GEOM_SPHERE, radius=r, physicsClientId=client)
        vis = p.createVisualShape(p.GEOM_SPHERE, radius=r, rgbaColor=look.rgba, physicsClientId=client)
    else:
        col = p.createCollisionShape(p.GEOM_CYLINDER, radius=r, height=look.height, physicsClientId=client)
        vis = p.createVisualShape(p.GEOM_CYLINDER, radius=r, length=look.height, rgbaColor=look.rgba,
                                  physicsClientId=client)
    body = p.createMultiBody(spec.mass_g / 1000, col, vis, basePosition=list(position),
                             baseOrientation=p.getQuaternionFromEuler([0, 0, yaw]), physicsClientId=client)
    p.changeDynamics(body, -1, lateralFriction=look.friction, restitution=look.restitution,
                     rollingFriction=look.rolling, spinningFriction=0.001, physicsClientId=client)
    return body
