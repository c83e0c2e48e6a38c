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

from dabi_exp.source.sim.motion import u64

# Stream ids of one seed (np.random.default_rng([seed, id])): 7 = object (the original stream, so
# object placements with cabinet_jitter = 0 are the ones recorded before the cabinet moved),
# 8 = cabinet. The operator (11, 12) and the cameras (13) have their own.
OBJECT_STREAM, CABINET_STREAM = 7, 8
# Outer half-width of the drawer (assets.CabinetGeometry: inner_half_y + its 6 mm side wall). The
# pulled-out drawer reaches over the table beside the object; kept pure here (no pybullet import).
DRAWER_HALF_WIDTH = 0.070
MAX_DRAWS = 1000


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


def clearance(placement: Placement) -> float:
    """y distance (m) from the object's centre to the side wall of the cabinet's drawer."""
    return abs(placement.object_xy[1] - placement.cabinet_xy[1]) - DRAWER_HALF_WIDTH


def draw_placement(scene_cfg, seed: int, range_scale: float = 1.0) -> Placement:
    """Nominal positions + uniform jitter, each jitter range times ``range_scale``.

    A placement whose object lies closer than ``scene.object_clearance`` to the pulled-out
    drawer's side wall is drawn again from the same streams (as a person setting up the scene
    would not put the object where the open gripper cannot reach around it without touching the
    drawer); so the first, accepted draw of a seed never changes when the rule is added.
    """
    s = float(range_scale)
    base = nominal(scene_cfg)
    obj_rng = np.random.default_rng([u64(seed), OBJECT_STREAM])
    cab_rng = np.random.default_rng([u64(seed), CABINET_STREAM])
    j = float(scene_cfg.object_jitter) * s
    cj = float(scene_cfg.get("cabinet_jitter", 0.0)) * s
    need = float(scene_cfg.get("object_clearance", 0.0))
    for _ in range(MAX_DRAWS):
        dx, dy = obj_rng.uniform(-j, j, 2)
        # yaw is not widened: the objects are round and ±π already covers every heading
        yaw = float(obj_rng.uniform(-1, 1) * float(scene_cfg.yaw_jitter))
        cx, cy = cab_rng.uniform(-cj, cj, 2) if cj > 0 else (0.0, 0.0)
        pl = Placement((base.object_xy[0] + float(dx), base.object_xy[1] + float(dy)), yaw,
                       (base.cabinet_xy[0] + float(cx), base.cabinet_xy[1] + float(cy)))
        if clearance(pl) >= need:
            return pl
    raise ValueError(f"source.scene: no placement of seed {seed} keeps object_clearance={need} m from the "
                     f"drawer in {MAX_DRAWS} draws; lower object_clearance or move scene.object_xy away")


def in_demo_range(scene_cfg, placement: Placement, tol: float = 1e-9) -> bool:
    """Whether ``placement`` lies inside the ranges the demos are drawn from (range_scale 1)."""
    base = nominal(scene_cfg)
    j, cj = float(scene_cfg.object_jitter), float(scene_cfg.get("cabinet_jitter", 0.0))
    d_obj = np.abs(np.subtract(placement.object_xy, base.object_xy))
    d_cab = np.abs(np.subtract(placement.cabinet_xy, base.cabinet_xy))
    return bool(np.all(d_obj <= j + tol) and np.all(d_cab <= cj + tol)
                and abs(placement.object_yaw) <= float(scene_cfg.yaw_jitter) + tol)


def trial_placement(source_cfg, seed: int, range_scale: float = 1.0) -> dict | None:
    """Put-in-Drawer's ``task.sim.placements`` hook: what results.json records of trial ``seed``'s
    placement (drawn without a simulator, so lock-step evaluators and tests see what the env
    will), and whether it lies inside the demos' ranges; None for a source without the sim's scene."""
    scene = source_cfg.get("scene") if hasattr(source_cfg, "get") else None
    if scene is None or "object_jitter" not in scene:
        return None
    placement = draw_placement(scene, seed, range_scale)
    return {**placement.as_meta(), "in_demo_range": in_demo_range(scene, placement)}
