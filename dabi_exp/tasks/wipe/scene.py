"""The PyBullet wipe world: table, the follower arm holding an eraser, and a patch of marks.

The arm, its torque-controlled joints and both cameras are the sim engine's
(:class:`dabi_exp.source.sim.arm_scene.ArmScene`); the world built around them is this task's. The eraser is a box fixed to the tool point (the gripper holds it from the
start); the marks are a grid of flat visual-only tiles on the table. A mark is wiped when, at a
control tick, its centre lies under the eraser's bottom face while the eraser presses on the
table with a normal force inside ``[force_min, force_max]`` N; a wiped mark is hidden, so the
cameras see the progress.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pybullet as p

from dabi_exp.source.sim import arm as A
from dabi_exp.source.sim.arm_scene import CAMERA_NAMES, ArmScene  # noqa: F401 (the cameras are the same)

from .patches import PATCHES

ERASER_HALF = (0.010, 0.015, 0.010)  # m in the tool frame: along the tool axis, across the fingers, sideways
ERASER_OFFSET = 0.010  # m from the tool point to the eraser's centre, along the tool axis
ERASER_REACH = ERASER_OFFSET + ERASER_HALF[0]  # tool point to the eraser's bottom face
ERASER_RGBA = (0.95, 0.85, 0.25, 1.0)
MARK_CELL = 0.01  # m, side of one mark tile
MARK_HEIGHT = 0.0004  # m, tiles float just above the table (no collision)


@dataclass(frozen=True)
class WipeSnapshot:
    eraser_xy: tuple[float, float]  # world m, centre of the eraser's bottom face
    eraser_height: float  # m of the bottom face above the table (negative: pressed in)
    force: float  # N, normal force of the eraser on the table (0 without contact)
    wiped: float  # share of the patch's marks wiped so far, 0..1
    patch_xy: tuple[float, float]
    patch_radius: float  # m, half the diagonal of the patch


class WipeScene(ArmScene):
    """One DIRECT pybullet client. ``build(patch, patch_xy, yaw, arm_q0)`` (re)creates the world
    from scratch, so equal inputs give bit-identical physics; ``wipe()`` after every physics step
    updates the marks."""

    def __init__(self, scene_cfg, dt: float, image_hw: tuple[int, int]):
        super().__init__(scene_cfg, dt, image_hw)
        self.force_band = (float(scene_cfg.force_min), float(scene_cfg.force_max))
        self.patch_name: str | None = None

    def build(self, patch_name: str, patch_xy, yaw: float, arm_q0: np.ndarray) -> None:
        c = self.client
        self._new_world()
        for j in range(-1, 6):
            p.changeDynamics(self.arm, j, lateralFriction=0.5, physicsClientId=c)
        self._pose_arm(arm_q0)
        self._zeros6 = [0.0] * 6
        self._build_eraser()
        self._build_marks(patch_name, patch_xy, yaw)
        self._table_as_background()

    def _build_eraser(self) -> None:
        c = self.client
        st = p.getLinkState(self.arm, A.TOOL_LINK, computeForwardKinematics=True, physicsClientId=c)
        pos, orn = np.array(st[4]), st[5]
        r = np.array(p.getMatrixFromQuaternion(orn)).reshape(3, 3)
        col = p.createCollisionShape(p.GEOM_BOX, halfExtents=ERASER_HALF, physicsClientId=c)
        vis = p.createVisualShape(p.GEOM_BOX, halfExtents=ERASER_HALF, rgbaColor=ERASER_RGBA, physicsClientId=c)
        mass = float(self.cfg.eraser_mass)
        self.eraser = p.createMultiBody(mass, col, vis, basePosition=(pos + r @ [ERASER_OFFSET, 0, 0]).tolist(),
                                        baseOrientation=orn, physicsClientId=c)
        p.changeDynamics(self.eraser, -1, lateralFriction=float(self.cfg.eraser_friction), physicsClientId=c)
        # held in the fingers: rigidly on the tool frame, and never in collision with the arm itself
        p.createConstraint(self.arm, A.TOOL_LINK, self.eraser, -1, p.JOINT_FIXED, [0, 0, 0],
                           [ERASER_OFFSET, 0, 0], [0, 0, 0], physicsClientId=c)
        for j in range(-1, p.getNumJoints(self.arm, physicsClientId=c)):
            p.setCollisionFilterPair(self.arm, self.eraser, j, -1, 0, physicsClientId=c)

    def _build_marks(self, patch_name: str, patch_xy, yaw: float) -> None:
        c = self.client
        look = PATCHES[patch_name]
        nx, ny = (max(1, int(round(s / MARK_CELL))) for s in look.size)
        u = (np.arange(nx) - (nx - 1) / 2) * MARK_CELL
        v = (np.arange(ny) - (ny - 1) / 2) * MARK_CELL
        uu, vv = np.meshgrid(u, v, indexing="ij")
        cy, sy = math.cos(yaw), math.sin(yaw)
        xs = patch_xy[0] + cy * uu.ravel() - sy * vv.ravel()
        ys = patch_xy[1] + sy * uu.ravel() + cy * vv.ravel()
        self.mark_xy = np.stack([xs, ys], axis=1)
        half = [0.5 * MARK_CELL * 0.96, 0.5 * MARK_CELL * 0.96, 0.5 * MARK_HEIGHT]
        vis = p.createVisualShape(p.GEOM_BOX, halfExtents=half, rgbaColor=look.rgba, physicsClientId=c)
        orn = p.getQuaternionFromEuler([0, 0, yaw])
        positions = [[float(x), float(y), 0.5 * MARK_HEIGHT + 0.0002] for x, y in self.mark_xy]
        ids = p.createMultiBody(0, -1, vis, batchPositions=positions, baseOrientation=orn, physicsClientId=c)
        self.marks = list(ids) if isinstance(ids, (list, tuple)) else [ids]
        self.mark_left = np.ones(len(self.marks), dtype=bool)
        self.patch_name, self.patch_xy, self.patch_yaw = patch_name, (float(patch_xy[0]), float(patch_xy[1])), float(yaw)
        self.patch_radius = 0.5 * math.hypot(*look.size)
        self.force = 0.0

    # -- contact and wiping ------------------------------------------------------------------
    def eraser_frame(self) -> tuple[np.ndarray, np.ndarray]:
        """Centre of the eraser's bottom face (world) and the eraser's rotation matrix."""
        pos, orn = p.getBasePositionAndOrientation(self.eraser, physicsClientId=self.client)
        r = np.array(p.getMatrixFromQuaternion(orn)).reshape(3, 3)
        return np.asarray(pos) + r[:, 0] * ERASER_HALF[0], r

    def normal_force(self) -> float:
        pts = p.getContactPoints(self.eraser, self.table, physicsClientId=self.client)
        return float(sum(pt[9] for pt in pts))

    def wipe(self) -> None:
        """After a physics step: measure the eraser's force and wipe the marks under it."""
        self.force = f = self.normal_force()
        lo, hi = self.force_band
        if not lo <= f <= hi or not self.mark_left.any():
            return
        bottom, r = self.eraser_frame()
        d = self.mark_xy - bottom[:2]
        # the face's in-plane axes: the eraser's y and z axes projected on the table
        a, b = r[:2, 1], r[:2, 2]
        na, nb = np.linalg.norm(a), np.linalg.norm(b)
        if na < 0.5 or nb < 0.5:  # tool far from pointing down: the face is not on the table
            return
        under = (np.abs(d @ (a / na)) <= ERASER_HALF[1]) & (np.abs(d @ (b / nb)) <= ERASER_HALF[2])
        hit = np.nonzero(under & self.mark_left)[0]
        for i in hit:
            p.changeVisualShape(self.marks[int(i)], -1, rgbaColor=[1, 1, 1, 0], physicsClientId=self.client)
        self.mark_left[hit] = False

    def wiped_share(self) -> float:
        return float(1.0 - self.mark_left.mean()) if len(self.mark_left) else 1.0

    def snapshot(self) -> WipeSnapshot:
        bottom, _ = self.eraser_frame()
        return WipeSnapshot((float(bottom[0]), float(bottom[1])), float(bottom[2]), self.force,
                            self.wiped_share(), self.patch_xy, self.patch_radius)
