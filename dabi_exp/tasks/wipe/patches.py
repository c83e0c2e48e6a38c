"""The patches a wipe demo or trial can ask for: what the marks look like and how big the
patch is. The task YAML (``conf/task/wipe.yaml``) lists which are trained; this is their look."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class PatchLook:
    size: tuple[float, float]  # m, patch extent along its own x and y (the operator strokes along the longer)
    rgba: tuple[float, float, float, float]  # colour of the marks


PATCHES: dict[str, PatchLook] = {
    "ink_blot": PatchLook((0.04, 0.04), (0.08, 0.08, 0.12, 1.0)),
    "marker_red": PatchLook((0.045, 0.03), (0.80, 0.10, 0.10, 1.0)),
    "marker_blue": PatchLook((0.03, 0.045), (0.10, 0.20, 0.80, 1.0)),
    "coffee_ring": PatchLook((0.04, 0.04), (0.40, 0.25, 0.10, 1.0)),
    "chalk_white": PatchLook((0.045, 0.035), (0.95, 0.95, 0.95, 1.0)),
    "marker_green": PatchLook((0.035, 0.035), (0.10, 0.60, 0.20, 1.0)),
    "crayon_purple": PatchLook((0.045, 0.03), (0.50, 0.15, 0.60, 1.0)),
    "soot_grey": PatchLook((0.03, 0.04), (0.35, 0.35, 0.35, 1.0)),
}


def check_patch_names(names, key: str) -> None:
    bad = [n for n in names if n not in PATCHES]
    if bad:
        raise ValueError(f"{key}: unknown patch(es) {bad}; the wipe task's patches are {list(PATCHES)}")
