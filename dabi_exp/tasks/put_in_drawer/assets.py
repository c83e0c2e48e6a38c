"""Put-in-Drawer's assets built from primitive shapes: the cabinet with its drawer and the Table I
objects (``createMultiBody``); the arm and the table are the sim engine's (``source/sim/arm.py``).

All geometry is in metres. The robot base sits at the world origin on the table top (z = 0), x
forward. The cabinet stands ahead of the robot; its drawer slides towards the robot (-x).
"""

from __future__ import annotations

from dataclasses import dataclass

import pybullet as p

from .objects import OBJECTS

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
