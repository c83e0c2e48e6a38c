"""Stage detector for the wipe task, over the scene's snapshots (one per camera period).

Cumulative and in order, as Put-in-Drawer's: a stage is credited only once every earlier one is.
- reach: the eraser's face over the patch (within its half-diagonal + ``reach_margin``) and
  near the table;
- contact: the normal force inside the band within ``contact_window`` s of first touching;
  touching and leaving the band for longer starts a new window only after the eraser leaves;
- half / clean: at least that share of the marks wiped;
- lift: the eraser's face ``lift_height`` above the table after cleaning.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from .scene import WipeSnapshot

STAGES: tuple[str, ...] = ("reach", "contact", "half", "clean", "lift")


@dataclass(frozen=True)
class WipeThresholds:
    reach_height: float = 0.015
    reach_margin: float = 0.03  # m beyond the patch's half-diagonal that still counts as over it
    contact_window: float = 1.0
    touch_force: float = 0.2
    half: float = 0.5
    clean: float = 0.9
    lift_height: float = 0.03

    @classmethod
    def from_cfg(cls, cfg) -> WipeThresholds:
        out = cls(**{k: float(cfg[k]) for k in cls.__dataclass_fields__ if k in cfg})
        for k in cls.__dataclass_fields__:
            if not getattr(out, k) >= 0:
                raise ValueError(f"source.stages.{k} must be >= 0, got {getattr(out, k)}")
        if not 0 < out.half <= out.clean <= 1:
            raise ValueError(f"source.stages: need 0 < half <= clean <= 1, got half={out.half}, clean={out.clean}")
        return out


class StageTracker:
    """Feed ``observe(snapshot, t)`` in time order; ``flags`` are the cumulative stages."""

    def __init__(self, th: WipeThresholds, force_band: tuple[float, float]):
        self.th, self.band = th, force_band
        self.flags = {s: False for s in STAGES}
        self.touch_t: float | None = None

    def observe(self, s: WipeSnapshot, t: float) -> dict[str, bool]:
        th, f = self.th, self.flags
        lo, hi = self.band
        near = math.dist(s.eraser_xy, s.patch_xy) <= s.patch_radius + th.reach_margin
        touching = s.force >= th.touch_force
        if not touching and s.eraser_height > th.reach_height:
            self.touch_t = None  # left the table: the next touch opens a new window
        elif touching and self.touch_t is None:
            self.touch_t = t
        now = {
            "reach": near and s.eraser_height <= th.reach_height,
            "contact": near and self.touch_t is not None and t - self.touch_t <= th.contact_window
            and lo <= s.force <= hi,
            "half": s.wiped >= th.half,
            "clean": s.wiped >= th.clean,
            "lift": s.eraser_height >= th.lift_height,
        }
        for i, name in enumerate(STAGES):
            if not f[name] and all(f[k] for k in STAGES[:i]) and now[name]:
                f[name] = True
        return dict(f)
