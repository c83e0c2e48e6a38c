"""Values a config or a recording names as "a number or a list of numbers", flattened."""

from __future__ import annotations

import numpy as np


def flat_numbers(value) -> list[float]:
    """``value`` (a number, or a list of numbers, nested any depth) as a flat list of floats.
    ValueError for anything else, a flag (bool) included: the caller names the key."""
    flat = np.asarray(value, dtype=object).reshape(-1)
    if any(isinstance(x, (bool, np.bool_)) for x in flat):
        raise ValueError("a flag, not a number or a list of numbers")
    try:
        return [float(x) for x in flat]
    except (TypeError, ValueError):
        raise ValueError("not a number or a list of numbers") from None
