"""The rollout half every sim task's env shares (Bi-ACT style: the policy's predicted leader
(θ, ω, τ) replaces the leader in the follower's four-channel controller): the camera rate, the
evaluation's placement range and rendering switch, the joint limits commands are clipped to,
and the trial's placement as results record it."""

from __future__ import annotations

from dabi_exp.tasks.seam import TaskEnv

from .arm_scene import CAMERA_NAMES, channel_limits


class SimTaskEnv(TaskEnv):
    """Mixed in after a task's rig (``class MyEnv(MyRig, SimTaskEnv)``, so the rig's ``close``
    ends the pybullet client); the env's ``__init__`` builds the rig, then calls
    :meth:`init_rollout`. A task sets ``placement_in_range(scene_cfg, placement) -> bool`` and
    stores its placement in ``self.placement`` at reset (an object with ``as_meta()``)."""

    camera_names: tuple[str, ...] = CAMERA_NAMES
    source_kinds = ("sim",)  # built from a sim source config (scene, rates, image size)

    @property
    def camera_hz(self) -> float:
        return float(self.cfg.camera_hz)

    def init_rollout(self, placement_range: float, render: bool) -> None:
        if not float(placement_range) > 0:
            raise ValueError(f"eval.placement_range must be positive, got {placement_range}")
        self.placement_range = float(placement_range)
        self.render = bool(render)
        self.joint_limits = channel_limits()  # (lower[5], upper[5]) of the angle channels
        self.placement = None
        self._follower = None

    @staticmethod
    def placement_in_range(scene_cfg, placement) -> bool:
        raise NotImplementedError

    def placement_record(self) -> dict:
        """This rollout's placement as evaluation records it per trial (world m, rad)."""
        if self.placement is None:
            raise RuntimeError(f"{type(self).__name__}.placement_record called before reset")
        return {**self.placement.as_meta(), "in_demo_range": self.placement_in_range(self.cfg.scene, self.placement)}
