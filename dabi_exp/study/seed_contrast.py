"""One planned contrast between two arms, paired by training seed, with a stated decision.

The table app compares every pair of methods with a bootstrap interval and Holm-adjusted sign-flip
tests; a pre-registered single contrast (an ablation of one config key, say) needs less and says
more: the mean of the per-seed differences, its t-interval over seeds (the bootstrap interval is
too narrow with few seeds), the exact sign-flip p, and which of four answers the plan's rule gives
(``better``, ``worse``, ``equivalent`` within a margin by two one-sided tests, ``not resolved``).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import asdict, dataclass

import numpy as np

from dabi_exp.report.statistics import sign_flip_test

DECISIONS = ("better", "worse", "equivalent", "not resolved")


@dataclass(frozen=True)
class SeedContrast:
    """``a - b`` over the seeds both arms have, in the units given (points of success)."""

    seeds: list[int]
    a: list[float]
    b: list[float]
    differences: list[float]
    mean: float
    sd: float | None
    ci95: tuple[float, float] | None        # t-interval, n - 1 degrees of freedom
    ci90: tuple[float, float] | None        # the two one-sided tests' interval
    p_sign_flip: float
    margin: float
    alpha: float
    decision: str

    def as_dict(self) -> dict:
        return asdict(self)


def _t_interval(d: np.ndarray, confidence: float) -> tuple[float, float] | None:
    if len(d) < 2:
        return None
    from scipy.stats import t

    half = float(t.ppf(0.5 + confidence / 2, len(d) - 1) * d.std(ddof=1) / math.sqrt(len(d)))
    return (float(d.mean() - half), float(d.mean() + half))


def seed_contrast(a: Mapping[int, float], b: Mapping[int, float], *, margin: float = 10.0,
                  alpha: float = 0.05) -> SeedContrast:
    """The paired contrast ``a - b`` over the seeds present in both mappings (seed -> value).

    Decision rule, in this order: ``better`` / ``worse`` when the sign-flip p is below ``alpha``
    (by the sign of the mean); ``equivalent`` when the ``1 - 2 alpha`` t-interval lies inside
    ``±margin``; else ``not resolved``. Seeds present in only one arm are left out of the pairing
    (the caller reports them); fewer than 2 shared seeds is refused.
    """
    if not (0 < alpha < 0.5):
        raise ValueError(f"seed_contrast: alpha must be in (0, 0.5), got {alpha}")
    if not margin > 0:
        raise ValueError(f"seed_contrast: margin must be positive, got {margin}")
    seeds = sorted(set(a) & set(b))
    if len(seeds) < 2:
        raise ValueError(f"seed_contrast: needs at least 2 seeds in both arms, got {seeds} "
                         f"(arm a has {sorted(a)}, arm b {sorted(b)})")
    va = np.array([float(a[s]) for s in seeds])
    vb = np.array([float(b[s]) for s in seeds])
    d = va - vb
    p, _exact = sign_flip_test(d)
    ci95 = _t_interval(d, 0.95)
    ci90 = _t_interval(d, 1 - 2 * alpha)
    sd = float(d.std(ddof=1)) if len(d) > 1 else None
    if p < alpha and d.mean() > 0:
        decision = "better"
    elif p < alpha and d.mean() < 0:
        decision = "worse"
    elif ci90 is not None and -margin < ci90[0] and ci90[1] < margin:
        decision = "equivalent"
    else:
        decision = "not resolved"
    return SeedContrast(seeds=seeds, a=va.tolist(), b=vb.tolist(), differences=d.tolist(),
                        mean=float(d.mean()), sd=sd, ci95=ci95, ci90=ci90, p_sign_flip=float(p),
                        margin=float(margin), alpha=float(alpha), decision=decision)
