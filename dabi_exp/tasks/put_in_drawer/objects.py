"""The objects of the paper's Table I. Names are a contract (docs/design.md §7.2, the put_in_drawer task): they appear in
``meta.yaml``, ``source.objects``, ``eval.objects`` and every table, in this order."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class ObjectSpec:
    name: str
    label: str  # as printed in the paper's tables
    trained: bool  # part of the training demonstrations in the paper
    size_mm: float  # Table I "Size [mm]"
    mass_g: float  # Table I "Weight [g]"


TABLE_I: tuple[ObjectSpec, ...] = (
    ObjectSpec("foam_ball", "Foam ball", True, 40, 3),
    ObjectSpec("red_bouncy", "Red bouncy", True, 30, 14),
    ObjectSpec("pink_bouncy", "Pink bouncy", True, 30, 14),
    ObjectSpec("black_bouncy", "Black bouncy", True, 30, 14),
    ObjectSpec("table_tennis", "Table tennis", True, 40, 2),
    ObjectSpec("bottle_cap", "Bottle cap", False, 29, 1),
    ObjectSpec("eye_cream", "Eye cream", False, 40, 24),
    ObjectSpec("glue_jar", "Glue jar", False, 45, 63),
)

OBJECTS: dict[str, ObjectSpec] = {spec.name: spec for spec in TABLE_I}
TRAINED_OBJECTS: tuple[str, ...] = tuple(s.name for s in TABLE_I if s.trained)
UNTRAINED_OBJECTS: tuple[str, ...] = tuple(s.name for s in TABLE_I if not s.trained)
ALL_OBJECTS: tuple[str, ...] = tuple(s.name for s in TABLE_I)
STAGES: tuple[str, ...] = ("open", "pick", "move", "place", "close")


def check_object_names(names, where: str) -> list[str]:
    """Return ``names`` as a list, or raise ValueError naming ``where`` and the unknown names."""
    names = list(names)
    unknown = [n for n in names if n not in OBJECTS]
    if unknown:
        raise ValueError(
            f"{where}: unknown object(s) {unknown}; known objects are {list(ALL_OBJECTS)}"
        )
    return names
