"""How big the object is in each camera, and how far its placement range moves it, in pixels at
the configured resolution: the first thing to check when a policy does not see (a 2-pixel ball
that moves 3 pixels sits inside one cell of a coarse feature map).

Measured by rendering, not by geometry: each camera's segmentation mask at the nominal placement
and at the four corners of the object's placement range (``scene.object_jitter``), with the arm
at two poses, home and above the object at ``operator.safe_z`` (where the approach starts to
descend); the object's size is the diameter of a disc of its pixel area.
"""

from __future__ import annotations

import numpy as np
import pybullet as p

from dabi_exp.source.sim.config import as_cfg
from dabi_exp.source.sim.motion import ik_down
from dabi_exp.tasks.seam import describe_footprint  # noqa: F401 - the text of the format returned here

from .config import check_source_cfg
from .placement import nominal
from .rig import HOME_GRIP, home_channels
from .scene import CAMERA_NAMES, DrawerScene


def _mask(scene: DrawerScene, camera: str) -> np.ndarray:
    view = scene._view_o if camera == "overhead" else scene._gripper_view()
    proj = scene._proj_o if camera == "overhead" else scene._proj_g
    out = p.getCameraImage(scene.w, scene.h, view, proj, renderer=p.ER_TINY_RENDERER, shadow=0,
                           physicsClientId=scene.client)
    seg = np.asarray(out[4]).reshape(scene.h, scene.w)
    return (seg & ((1 << 24) - 1)) == scene.object  # pybullet packs the link index above bit 24


def pixel_footprint(source_cfg, object_name: str | None = None) -> dict:
    """Per camera and arm pose: the object's diameter in pixels at the nominal placement, and the
    largest shift of its centre over the corners of the placement range (None where it is out of
    view)."""
    cfg = as_cfg(source_cfg)
    check_source_cfg(cfg)
    name = object_name or str(next(iter(cfg.objects)))
    scene = DrawerScene(cfg.scene, 1.0 / float(cfg.robot_hz), (int(cfg.image.height), int(cfg.image.width)))
    base = nominal(cfg.scene)
    j = float(cfg.scene.object_jitter)
    spots = [base.object_xy] + [(base.object_xy[0] + sx * j, base.object_xy[1] + sy * j)
                                for sx in (-1, 1) for sy in (-1, 1)]
    above = np.append(ik_down((base.object_xy[0], base.object_xy[1], float(cfg.operator.safe_z))), HOME_GRIP)
    poses = {"home": home_channels(), "above_object": above}
    out: dict = {"object": name, "image": [int(cfg.image.height), int(cfg.image.width)],
                 "placement_range_m": j, "cameras": {}}
    try:
        for cam in CAMERA_NAMES:
            for pose, q0 in poses.items():
                if cam == "overhead" and pose != "home":
                    continue  # the overhead view does not move with the arm
                centres, size = [], None
                for k, xy in enumerate(spots):
                    scene.build(name, xy, 0.0, q0, base.cabinet_xy)
                    m = _mask(scene, cam)
                    if not m.any():
                        centres.append(None)
                        continue
                    rows, cols = np.nonzero(m)
                    centres.append((rows.mean(), cols.mean()))
                    if k == 0:
                        size = float(2.0 * np.sqrt(m.sum() / np.pi))
                seen = [c for c in centres if c is not None]
                shift = None
                if centres[0] is not None and len(seen) > 1:
                    shift = float(max(np.hypot(c[0] - centres[0][0], c[1] - centres[0][1]) for c in seen[1:]))
                key = cam if cam == "overhead" else f"{cam}@{pose}"
                out["cameras"][key] = {"object_px": None if size is None else round(size, 2),
                                       "placement_shift_px": None if shift is None else round(shift, 2),
                                       "in_view": f"{len(seen)}/{len(spots)}"}
    finally:
        scene.close()
    return out
