"""The PyBullet Put-in-Drawer world: the shared arm scene (table, follower arm, two cameras) plus
the cabinet with its drawer and one object, and the snapshot its stage detector reads."""

from __future__ import annotations

import numpy as np
import pybullet as p

from dabi_exp.source.sim import arm
from dabi_exp.source.sim.arm_scene import CAMERA_NAMES, ArmScene, channel_limits  # noqa: F401 (the task's cameras)

from . import assets as A
from .stages import SimSnapshot


class DrawerScene(ArmScene):
    """``build(object_name, object_xy, yaw, arm_q0, cabinet_xy)`` (re)creates the world from
    scratch so that equal inputs give bit-identical physics."""

    def __init__(self, scene_cfg, dt: float, image_hw: tuple[int, int]):
        super().__init__(scene_cfg, dt, image_hw)
        self.geom = A.CabinetGeometry(front_x=float(scene_cfg.cabinet_x))
        self.object_name: str | None = None

    # -- world ----------------------------------------------------------------------------------
    def build(self, object_name: str, object_xy, yaw: float, arm_q0: np.ndarray, cabinet_xy=None) -> None:
        """``cabinet_xy``: world (x of the front face, y of the centre line); None = the config's
        nominal ``scene.cabinet_x`` / ``scene.cabinet_y``."""
        c, cfg = self.client, self.cfg
        if cabinet_xy is None:
            cabinet_xy = (float(cfg.cabinet_x), float(cfg.get("cabinet_y", 0.0)))
        self.geom = A.CabinetGeometry(front_x=float(cabinet_xy[0]), center_y=float(cabinet_xy[1]))
        self._new_world()
        self.cabinet = A.create_cabinet(c, self.geom, float(cfg.drawer_mass), float(cfg.drawer_surface_friction))
        # Drawer runners: a velocity motor at zero speed with a small force is Coulomb friction.
        p.setJointMotorControl2(self.cabinet, 0, p.VELOCITY_CONTROL, targetVelocity=0,
                                force=float(cfg.drawer_friction), physicsClientId=c)
        for j in arm.FINGER_JOINTS:
            p.changeDynamics(self.arm, j, lateralFriction=float(cfg.finger_friction),
                             spinningFriction=float(cfg.finger_spinning_friction), physicsClientId=c)
        for j in range(-1, 4):
            p.changeDynamics(self.arm, j, lateralFriction=0.5, physicsClientId=c)
        self._pose_arm(arm_q0)
        self.object_name = object_name
        hz = A.object_half_height(object_name)
        self.object_half_height = hz
        self.object = A.create_object(c, object_name, [object_xy[0], object_xy[1], hz + 0.0005], yaw)
        self._zeros6 = [0.0] * 6
        self._table_as_background()

    # -- state for operator / stages ---------------------------------------------------------------
    def drawer_q(self) -> float:
        return float(p.getJointState(self.cabinet, 0, physicsClientId=self.client)[0])

    def object_pose(self) -> tuple[np.ndarray, np.ndarray]:
        pos, orn = p.getBasePositionAndOrientation(self.object, physicsClientId=self.client)
        return np.array(pos), np.array(orn)

    def snapshot(self) -> SimSnapshot:
        g, q = self.geom, self.drawer_q()
        pos, _ = self.object_pose()
        vel, _ = p.getBaseVelocity(self.object, physicsClientId=self.client)
        fingers = sum(self._touching(self.arm, self.object, link_a=j) for j in arm.FINGER_JOINTS)
        x0 = g.front_x - q
        return SimSnapshot(
            drawer_q=q,
            object_pos=tuple(float(v) for v in pos),
            object_speed=float(np.linalg.norm(vel)),
            object_half_height=self.object_half_height,
            finger_contacts=int(fingers),
            touching_table=self._touching(self.object, self.table),
            touching_drawer=self._touching(self.object, self.cabinet, link_b=0),
            drawer_inner=(x0 + g.inner_x[0], x0 + g.inner_x[1], g.center_y - g.inner_half_y,
                          g.center_y + g.inner_half_y, g.floor_z, g.wall_top_z),
            opening_x_max=g.front_x,
            table_z=0.0,
        )
