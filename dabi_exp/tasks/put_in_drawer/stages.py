"""Stage detector for Put-in-Drawer (Table II): pure functions over a small state snapshot.

Stages are cumulative and latch in order: a stage is credited only at a moment when every
earlier stage has already been credited (so ``place`` before ``move`` never counts).
"""

from __future__ import annotations

from dataclasses import dataclass

from .objects import STAGES


@dataclass(frozen=True)
class SimSnapshot:
    drawer_q: float  # drawer opening (m), 0 = shut
    object_pos: tuple[float, float, float]  # world (m)
    object_speed: float  # m/s
    object_half_height: float  # m (centre to bottom)
    finger_contacts: int  # number of fingers touching the object (0..2)
    touching_table: bool
    touching_drawer: bool
    drawer_inner: tuple[float, float, float, float, float, float]  # world x0,x1,y0,y1,floor z,wall-top z
    opening_x_max: float  # world x of the cabinet front: the drawer is open to the sky for x below it
    table_z: float = 0.0


@dataclass(frozen=True)
class StageThresholds:
    open_min: float = 0.06  # m of drawer travel that counts as open
    lift_min: float = 0.01  # m the object's bottom must rise above the table
    close_max: float = 0.01  # m of drawer travel that still counts as shut
    inside_margin: float = 0.002  # m the object's centre must be inside the drawer walls
    rest_speed: float = 0.05  # m/s below which a released object is resting

    @classmethod
    def from_cfg(cls, cfg) -> StageThresholds:
        out = cls(**{k: float(cfg[k]) for k in cls.__dataclass_fields__ if k in cfg})
        for k in cls.__dataclass_fields__:
            if getattr(out, k) < 0:
                raise ValueError(f"source.stages.{k} must be >= 0, got {getattr(out, k)}")
        if out.close_max >= out.open_min:
            raise ValueError("source.stages.close_max must be below source.stages.open_min")
        return out


def empty_stages() -> dict[str, bool]:
    return {s: False for s in STAGES}


def held(s: SimSnapshot, th: StageThresholds) -> bool:
    """Both fingers on the object, and it is off the table."""
    bottom = s.object_pos[2] - s.object_half_height
    return s.finger_contacts >= 2 and not s.touching_table and bottom >= s.table_z + th.lift_min


def in_drawer_xy(s: SimSnapshot, th: StageThresholds) -> bool:
    x0, x1, y0, y1, _, _ = s.drawer_inner
    x, y, _ = s.object_pos
    m = th.inside_margin
    return x0 + m <= x <= x1 - m and y0 + m <= y <= y1 - m


def over_opening(s: SimSnapshot, th: StageThresholds) -> bool:
    """Object centre above the part of the drawer that is out of the cabinet."""
    x0, _, y0, y1, _, _ = s.drawer_inner
    x, y, _ = s.object_pos
    m = th.inside_margin
    return x0 + m <= x <= s.opening_x_max - m and y0 + m <= y <= y1 - m


def inside_drawer(s: SimSnapshot, th: StageThresholds) -> bool:
    """Object within the drawer's walls and below their top (resting or not)."""
    _, _, _, _, floor, top = s.drawer_inner
    bottom = s.object_pos[2] - s.object_half_height
    return in_drawer_xy(s, th) and floor - 0.005 <= bottom <= top


def conditions(s: SimSnapshot, th: StageThresholds) -> dict[str, bool]:
    """Each stage's condition at this instant (not cumulative)."""
    return {
        "open": s.drawer_q >= th.open_min,
        "pick": held(s, th),
        "move": held(s, th) and over_opening(s, th),
        "place": s.finger_contacts == 0 and inside_drawer(s, th) and s.touching_drawer
        and s.object_speed <= th.rest_speed,
        "close": s.drawer_q <= th.close_max and inside_drawer(s, th),
    }


def update_stages(flags: dict[str, bool], s: SimSnapshot, th: StageThresholds) -> dict[str, bool]:
    """New cumulative flags after observing ``s`` (``flags`` is not modified)."""
    out = dict(flags)
    now = conditions(s, th)
    for i, name in enumerate(STAGES):
        if not out[name] and all(out[k] for k in STAGES[:i]) and now[name]:
            out[name] = True
    return out
