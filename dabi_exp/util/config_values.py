"""Checks of single config values, each raising a ``ValueError`` that names the config key.

Hydra passes ``seed=abc`` through as the string ``'abc'``; without a check the first ``int()``
deep inside the run fails with "invalid literal for int()" and no key. These helpers are called
when an app starts, before any recording, training or rollout.
"""

from __future__ import annotations

import difflib
import math
from collections.abc import Iterable
from typing import Any

# pl.seed_everything / numpy accept seeds in [0, 2**32 - 1].
SEED_MAX = 2**32 - 1


def is_int(value: Any) -> bool:
    return isinstance(value, int) and not isinstance(value, bool)


def is_number(value: Any) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool)


def need_int(value: Any, key: str, minimum: int | None = None, maximum: int | None = None,
             allow: Iterable[Any] = ()) -> Any:
    """``value`` if it is an integer in [minimum, maximum] (or one of ``allow``), else ValueError."""
    allowed = tuple(allow)
    if any(type(value) is type(a) and value == a for a in allowed):
        return value
    bounds = ""
    if minimum is not None and maximum is not None:
        bounds = f" in [{minimum}, {maximum}]"
    elif minimum is not None:
        bounds = f" >= {minimum}"
    extra = "".join(f" or {a!r}" for a in allowed)
    if not is_int(value) or (minimum is not None and value < minimum) or \
            (maximum is not None and value > maximum):
        raise ValueError(f"{key} must be an integer{bounds}{extra}, got {value!r}")
    return value


def need_number(value: Any, key: str, low: float | None = None, high: float | None = None,
                low_open: bool = False, allow_none: bool = False) -> Any:
    """A finite number in [low, high] ((low, high] with ``low_open``), or None when allowed."""
    if value is None and allow_none:
        return value
    ok = is_number(value) and math.isfinite(value)
    if ok and low is not None:
        ok = value > low if low_open else value >= low
    if ok and high is not None:
        ok = value <= high
    if not ok:
        lo = "" if low is None else ("(" if low_open else "[") + f"{low}, "
        rng = f" in {lo}{'inf)' if high is None else f'{high}]'}" if low is not None else ""
        none = " or null" if allow_none else ""
        raise ValueError(f"{key} must be a number{rng}{none}, got {value!r}")
    return value


def check_seed(value: Any, key: str = "seed") -> int:
    return need_int(value, key, 0, SEED_MAX)


def check_threads(value: Any, key: str = "threads") -> Any:
    if value is None or value == "auto":
        return value
    return need_int(value, key, 1, allow=("auto",))


def unknown_keys(keys: Iterable[str], known: Iterable[str], prefix: str) -> str | None:
    """A message naming every key of ``keys`` not in ``known`` (with a close match), or None."""
    known = sorted(set(known))
    bad = [k for k in keys if k not in known]
    if not bad:
        return None
    parts = []
    for k in bad:
        close = difflib.get_close_matches(k, known, n=1)
        parts.append(f"{prefix}.{k}" + (f" (did you mean {prefix}.{close[0]}?)" if close else ""))
    return f"unknown {prefix} config key(s): {', '.join(parts)}"
