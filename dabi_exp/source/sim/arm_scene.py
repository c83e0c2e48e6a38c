"""The world every sim task shares: one DIRECT pybullet client with the table, the follower arm
(torque-controlled joints, mirrored fingers) and the two cameras (overhead, gripper), rendered
with TinyRenderer. A task's scene subclasses :class:`ArmScene`, builds the rest of its world in
``build`` (starting from :meth:`ArmScene._new_world`, ending with
:meth:`ArmScene._table_as_background`) and reads its own snapshot for the stage detector."""

from __future__ import annotations

import math

import numpy as np
import pybullet as p

from . import arm
from . import kinematics as K

CAMERA_NAMES: tuple[str, ...] = ("overhead", "gripper")


class ArmScene:
    """Equal inputs to a task's ``build`` give bit-identical physics: the world is made anew."""

    def __init__(self, scene_cfg, dt: float, image_hw: tuple[int, int]):
        self.cfg = scene_cfg
        self.dt = dt
        self.h, self.w = int(image_hw[0]), int(image_hw[1])
        self.client = p.connect(p.DIRECT)
        self.urdf = arm.arm_urdf_path()
        self._ks = float(scene_cfg.finger_sync_stiffness)  # read once: OmegaConf access is slow per tick
        self._ds = float(scene_cfg.finger_sync_damping)
        self._mount = np.asarray(scene_cfg.gripper_cam_mount, dtype=float)
        self._tilt = math.tan(math.radians(float(scene_cfg.gripper_cam_tilt_deg)))
        fov_o = float(scene_cfg.overhead_fov)
        self._proj_o = p.computeProjectionMatrixFOV(fov_o, self.w / self.h, 0.05, 2.0)
        self._proj_g = p.computeProjectionMatrixFOV(float(scene_cfg.gripper_fov), self.w / self.h, 0.01, 1.0)
        eye = list(scene_cfg.overhead_eye)
        target = list(scene_cfg.overhead_target)
        self._view_o = p.computeViewMatrix(eye, target, [1, 0, 0])

    # -- world ----------------------------------------------------------------------------------
    def _new_world(self) -> None:
        """An empty world with this scene's physics settings, the table and the arm (unposed)."""
        c, cfg = self.client, self.cfg
        p.resetSimulation(physicsClientId=c)
        p.setGravity(0, 0, -9.81, physicsClientId=c)
        p.setPhysicsEngineParameter(fixedTimeStep=self.dt, numSolverIterations=int(cfg.solver_iterations),
                                    deterministicOverlappingPairs=1, physicsClientId=c)
        self.table = arm.create_table(c, float(cfg.table_friction))
        self.arm = p.loadURDF(self.urdf, [0, 0, 0], useFixedBase=True, flags=p.URDF_USE_INERTIA_FROM_FILE,
                              physicsClientId=c)

    def _pose_arm(self, arm_q0) -> None:
        """The arm at ``arm_q0`` (4 arm angles, the finger opening), actuated by torque only."""
        c = self.client
        self.joints = list(arm.ARM_JOINTS + arm.FINGER_JOINTS)
        for j, q in zip(arm.ARM_JOINTS, arm_q0[:4]):
            p.resetJointState(self.arm, j, float(q), physicsClientId=c)
        for j in arm.FINGER_JOINTS:
            p.resetJointState(self.arm, j, float(arm_q0[4]), physicsClientId=c)
        # Disable the default velocity motors so TORQUE_CONTROL is the only actuation.
        p.setJointMotorControlArray(self.arm, self.joints, p.VELOCITY_CONTROL, forces=[0.0] * 6,
                                    physicsClientId=c)

    def _table_as_background(self) -> None:
        """With ``scene.table_as_background`` (default on): TinyRenderer's cost is mostly filling
        the big table triangles, and the flat table renders as one uniform colour (no shadows).
        Render it once, then hide it and paint the empty (far-depth) pixels with that colour:
        identical frames, ~3x faster. Called last in a build, once the world is complete."""
        self._table_rgb = None
        if bool(self.cfg.get("table_as_background", True)):
            img, _ = self._raw("overhead")
            p.changeVisualShape(self.table, -1, rgbaColor=[1, 1, 1, 0], physicsClientId=self.client)
            _, depth2 = self._raw("overhead")
            bg = depth2 >= 1.0 - 1e-7
            self._table_rgb = np.median(img[bg], axis=0).astype(np.uint8) if bg.any() else \
                np.array([171, 133, 90], np.uint8)

    def close(self) -> None:
        if self.client is not None:
            p.disconnect(physicsClientId=self.client)
            self.client = None

    # -- follower I/O ------------------------------------------------------------------------------
    def joint_positions(self) -> np.ndarray:
        """6 raw joint positions (4 arm + 2 fingers)."""
        states = p.getJointStates(self.arm, self.joints, physicsClientId=self.client)
        return np.array([s[0] for s in states])

    @staticmethod
    def to_channels(q6: np.ndarray) -> np.ndarray:
        """6 joints -> 5 channels; the gripper channel is the mean finger travel."""
        return np.array([q6[0], q6[1], q6[2], q6[3], 0.5 * (q6[4] + q6[5])])

    def gravity(self, q6: np.ndarray) -> np.ndarray:
        """Gravity torque of the 5 channels at ``q6`` (the modelled part removed by the RFOB)."""
        g = p.calculateInverseDynamics(self.arm, list(q6), self._zeros6, self._zeros6,
                                       physicsClientId=self.client)
        return np.array([g[0], g[1], g[2], g[3], 0.5 * (g[4] + g[5])])

    def apply(self, tau5: np.ndarray, q6: np.ndarray, v6: np.ndarray | None = None) -> None:
        """Apply channel torques; the gripper force goes to both fingers, plus a stiff coupling
        that keeps them mirrored (stands in for ROBOTIS's single-motor linkage)."""
        ks, ds = self._ks, self._ds
        diff = q6[4] - q6[5]
        ddiff = 0.0 if v6 is None else v6[4] - v6[5]
        sync = ks * diff + ds * ddiff
        forces = [tau5[0], tau5[1], tau5[2], tau5[3], tau5[4] - sync, tau5[4] + sync]
        p.setJointMotorControlArray(self.arm, self.joints, p.TORQUE_CONTROL, forces=forces,
                                    physicsClientId=self.client)

    def joint_velocities(self) -> np.ndarray:
        states = p.getJointStates(self.arm, self.joints, physicsClientId=self.client)
        return np.array([s[1] for s in states])

    def read(self) -> tuple[np.ndarray, np.ndarray]:
        states = p.getJointStates(self.arm, self.joints, physicsClientId=self.client)
        return np.array([s[0] for s in states]), np.array([s[1] for s in states])

    def step(self) -> None:
        p.stepSimulation(physicsClientId=self.client)

    def _touching(self, a, b, link_a=None, link_b=None) -> bool:
        kw = {}
        if link_a is not None:
            kw["linkIndexA"] = link_a
        if link_b is not None:
            kw["linkIndexB"] = link_b
        return len(p.getContactPoints(a, b, physicsClientId=self.client, **kw)) > 0

    # -- cameras ---------------------------------------------------------------------------------
    def _gripper_view(self):
        st = p.getLinkState(self.arm, arm.LINK5, computeForwardKinematics=True, physicsClientId=self.client)
        pos, orn = np.array(st[4]), st[5]
        r = np.array(p.getMatrixFromQuaternion(orn)).reshape(3, 3)
        eye = pos + r @ self._mount  # mount point in the link5 (wrist) frame
        ray = r @ np.array([1.0, 0.0, -self._tilt])
        return p.computeViewMatrix(eye.tolist(), (eye + ray).tolist(), (r @ np.array([0, 0, 1.0])).tolist())

    def _raw(self, name: str) -> tuple[np.ndarray, np.ndarray]:
        if name == "overhead":
            view, proj = self._view_o, self._proj_o
        elif name == "gripper":
            view, proj = self._gripper_view(), self._proj_g
        else:
            raise KeyError(f"unknown camera {name!r}; cameras are {CAMERA_NAMES}")
        out = p.getCameraImage(self.w, self.h, view, proj, renderer=p.ER_TINY_RENDERER,
                               flags=p.ER_NO_SEGMENTATION_MASK, shadow=0, physicsClientId=self.client)
        rgb = np.asarray(out[2], dtype=np.uint8).reshape(self.h, self.w, 4)[:, :, :3]
        return rgb, np.asarray(out[3]).reshape(self.h, self.w)

    def render(self, name: str) -> np.ndarray:
        """RGB uint8[H, W, 3] of camera ``name`` (TinyRenderer, DIRECT mode)."""
        rgb, depth = self._raw(name)
        rgb = rgb.copy()
        if self._table_rgb is not None:
            rgb[depth >= 1.0 - 1e-7] = self._table_rgb
        return rgb



def channel_limits() -> tuple[np.ndarray, np.ndarray]:
    return K.LOWER.copy(), K.UPPER.copy()
