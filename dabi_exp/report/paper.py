"""The paper's Table II (Put-in-Drawer, real robot), as data.

Transcribed from the paper's table ``tab:ER`` row by row, under the Put-in-Drawer task's object
names. Each object was evaluated five times; values are percent of those 5 trials reaching each
cumulative stage; ``total`` is the paper's Total column (equal to Close everywhere in the paper).
"""

from __future__ import annotations

PAPER_TRIALS_PER_OBJECT = 5
PAPER_COLUMNS: tuple[str, ...] = ("open", "pick", "move", "place", "close", "total")

# our augment choice name -> the paper's method name
PAPER_METHOD_NAMES: dict[str, str] = {
    "downsample": "Method 1 (Downsampling without Augmentation)",
    "forward": "Method 2 (Downsampling and Augmentation)",
    "dabi": "Method 3 (DABI)",
}
PAPER_METHOD_SHORT: dict[str, str] = {
    "downsample": "Method 1",
    "forward": "Method 2",
    "dabi": "Method 3",
}

#                         open pick move place close total
_M1 = {
    "foam_ball":    (60, 40, 40, 40, 40, 40),
    "red_bouncy":   (20, 20, 20, 20, 20, 20),
    "pink_bouncy":  (0, 0, 0, 0, 0, 0),
    "black_bouncy": (0, 0, 0, 0, 0, 0),
    "table_tennis": (40, 0, 0, 0, 0, 0),
    "bottle_cap":   (40, 0, 0, 0, 0, 0),
    "eye_cream":    (0, 0, 0, 0, 0, 0),
    "glue_jar":     (40, 40, 40, 40, 40, 40),
}
_M2 = {
    "foam_ball":    (100, 100, 100, 100, 100, 100),
    "red_bouncy":   (60, 60, 60, 60, 60, 60),
    "pink_bouncy":  (80, 80, 80, 80, 80, 80),
    "black_bouncy": (100, 80, 80, 80, 80, 80),
    "table_tennis": (80, 80, 80, 80, 80, 80),
    "bottle_cap":   (40, 40, 40, 40, 40, 40),
    "eye_cream":    (80, 80, 80, 80, 80, 80),
    "glue_jar":     (40, 40, 40, 40, 40, 40),
}
_M3 = {
    "foam_ball":    (100, 100, 100, 100, 100, 100),
    "red_bouncy":   (80, 80, 80, 80, 80, 80),
    "pink_bouncy":  (100, 100, 100, 100, 100, 100),
    "black_bouncy": (80, 80, 80, 80, 80, 80),
    "table_tennis": (100, 100, 100, 100, 100, 100),
    "bottle_cap":   (100, 100, 100, 100, 100, 100),
    "eye_cream":    (100, 100, 100, 100, 100, 100),
    "glue_jar":     (100, 100, 100, 100, 100, 100),
}

# method -> object -> column -> percent
PAPER_TABLE2: dict[str, dict[str, dict[str, float]]] = {
    method: {obj: dict(zip(PAPER_COLUMNS, map(float, row))) for obj, row in rows.items()}
    for method, rows in (("downsample", _M1), ("forward", _M2), ("dabi", _M3))
}


def paper_row(method: str, obj: str) -> dict[str, float] | None:
    """The paper's percentages for ``method`` (our name) and ``obj``, or None if not in Table II."""
    return PAPER_TABLE2.get(method, {}).get(obj)


def has_paper(method: str) -> bool:
    return method in PAPER_TABLE2
