"""The sim rig both the demo recorder (Teleop) and the rollout env (PutInDrawerEnv) stand on:
one pybullet scene with the controller parameters, stage thresholds and camera timing of a source
config, the home pose, and where a seed puts the object and the cabinet (so a demo and a rollout
with one seed agree; see ``placement``)."""

from __future__ import annotations

import numpy as np

from dabi_exp.source.sim.config import as_cfg
from dabi_exp.source.sim.motion import ik_down
from dabi_exp.source.sim.rig import BilateralRig

from .config import check_source_cfg
from .placement import Placement, draw_placement
from .scene import DrawerScene
from .stages import StageThresholds

HOME_XYZ = (0.14, 0.0, 0.12)  # tool point at the start of every demo / rollout
HOME_GRIP = -0.008


def home_channels() -> np.ndarray:
    return np.append(ik_down(HOME_XYZ), HOME_GRIP)


def object_placement(scene_cfg, seed: int) -> tuple[tuple[float, float], float]:
    """Object (x, y) and yaw for ``seed`` (see :func:`placement.draw_placement`)."""
    pl = draw_placement(scene_cfg, seed)
    return pl.object_xy, pl.object_yaw


class SimRig(BilateralRig):
    def __init__(self, source_cfg):
        source_cfg = as_cfg(source_cfg)
        check_source_cfg(source_cfg)
        super().__init__(source_cfg, StageThresholds.from_cfg(source_cfg.stages), DrawerScene)

    def place_object(self, object_name: str, seed: int, start=None,
                     range_scale: float = 1.0) -> tuple[Placement, np.ndarray]:
        """Rebuild the world with ``object_name`` and the cabinet where ``seed`` puts them
        (jitter ranges times ``range_scale``) and the arm at ``start`` (5 channels; None = the
        home pose). Returns (placement, start channels)."""
        pl = draw_placement(self.cfg.scene, seed, range_scale)
        th0 = home_channels() if start is None else np.asarray(start, dtype=float)
        self.scene.build(object_name, pl.object_xy, pl.object_yaw, th0, pl.cabinet_xy)
        return pl, th0
