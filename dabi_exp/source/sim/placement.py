"""Where things stand in one demo or rollout: the object's (x, y) and yaw and the cabinet's (x, y),
drawn from a seed (``source.scene``: ``object_jitter``, ``yaw_jitter``, ``cabinet_jitter``).

Each quantity has its own random stream of the seed, so a demo and a rollout with one seed see
the same placement, and turning one jitter on or off never moves the others. ``range_scale``
widens the position jitter ranges (evaluation uses > 1 so that some placements lie outside the range the
demos were drawn from).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

# Stream ids of one seed (np.random.default_rng([seed, id])): 7 = object (the original stream, so
# object placements with cabinet_jitter = 0 are the ones recorded before the cabinet moved),
# 8 = cabinet. The operator (11, 12) and the cameras (13) have their own.
OBJECT_STREAM, CABINET_STREAM = 7, 8


def u64(seed: int) -> int:
    """Any int seed (negative too) as a SeedSequence-friendly non-negative int."""
    return int(seed) & 0xFFFFFFFFFFFFFFFF


@dataclass(frozen=True)
class Placement:
    object_xy: tuple[float, float]  # world m
    object_yaw: float  # rad
    cabinet_xy: tuple[float, float]  # world m of the cabinet's front face (x) and centre line (y)

    def as_meta(self) -> dict:
        """The fields every sim episode's meta.yaml and every evaluation trial record."""
        return {"object_xy": [float(v) for v in self.object_xy], "object_yaw": float(self.object_yaw),
                "cabinet_xy": [float(v) for v in self.cabinet_xy]}


def nominal(scene_cfg) -> Placement:
    """The placement with every jitter at zero."""
    return Placement(tuple(float(v) for v in scene_cfg.object_xy), 0.0,
                     (float(scene_cfg.cabinet_x), float(scene_cfg.get("cabinet_y", 0.0))))


def draw_placement(scene_cfg, seed: int, range_scale: float = 1.0) -> Placement:
    """Nominal positions + uniform jitter, each jitter range times ``range_scale``."""
    s = float(range_scale)
    base = nominal(scene_cfg)
    rng = np.random.default_rng([u64(seed), OBJECT_STREAM])
    j = float(scene_cfg.object_jitter) * s
    dx, dy = rng.uniform(-j, j, 2)
    # yaw is not widened: the objects are round and ±π already covers every heading
    yaw = float(rng.uniform(-1, 1) * float(scene_cfg.yaw_jitter))
    cj = float(scene_cfg.get("cabinet_jitter", 0.0)) * s
    cx, cy = np.random.default_rng([u64(seed), CABINET_STREAM]).uniform(-cj, cj, 2) if cj > 0 else (0.0, 0.0)
    return Placement((base.object_xy[0] + float(dx), base.object_xy[1] + float(dy)), yaw,
                     (base.cabinet_xy[0] + float(cx), base.cabinet_xy[1] + float(cy)))


def in_demo_range(scene_cfg, placement: Placement, tol: float = 1e-9) -> bool:
    """Whether ``placement`` lies inside the ranges the demos are drawn from (range_scale 1)."""
    base = nominal(scene_cfg)
    j, cj = float(scene_cfg.object_jitter), float(scene_cfg.get("cabinet_jitter", 0.0))
    d_obj = np.abs(np.subtract(placement.object_xy, base.object_xy))
    d_cab = np.abs(np.subtract(placement.cabinet_xy, base.cabinet_xy))
    return bool(np.all(d_obj <= j + tol) and np.all(d_cab <= cj + tol)
                and abs(placement.object_yaw) <= float(scene_cfg.yaw_jitter) + tol)
