"""How many training seeds a paired study needs: power of the sign-flip test and of the
equivalence rule, by simulating the study's own two-level noise.

A study contrasts two methods paired by training seed. Each seed's success is a draw at two
levels: the seed's own success rate (its spread over seeds is ``seed_sd``, in points) and the
trials that score it (binomial, ``trials`` per job). :func:`power` simulates that many studies of
``n_seeds`` seeds with a true difference ``effect`` and says how often the analysis the plan fixes
gives the answer it should:

- ``kind="detect"``: the exact two-sided sign-flip p (as :func:`dabi_exp.report.statistics.sign_flip_test`
  computes it) is below ``alpha``;
- ``kind="equivalence"``: the ``1 - 2 alpha`` t-interval of the mean difference lies inside
  ``±margin`` (two one-sided tests), the rule of :func:`seed_contrast.seed_contrast`.

:func:`seed_sd_from_pairs` estimates ``seed_sd`` from calibration settings run at 2+ seeds, taking
the binomial part out (method of moments), so the plan's power analysis is built from measured
spread, not a guess. :func:`seeds_needed` is the smallest seed count reaching the target power.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from dabi_exp.report.statistics import random_generator

KINDS = ("detect", "equivalence")
MAX_SEEDS = 32  # 2**16 sign patterns per half: the exact count stays in memory


def exact_sign_flip_p(differences: np.ndarray) -> np.ndarray:
    """Exact two-sided sign-flip p for each row of ``differences`` (sims x seeds).

    The same p as :func:`dabi_exp.report.statistics.sign_flip_test` (which asks scipy to enumerate all 2**n
    patterns, ~10 ms a call at 16 seeds: too slow for thousands of simulated studies), found by
    meeting in the middle: the signed sums of each half of the seeds are enumerated (2**(n/2)
    each) and the patterns whose total reaches the observed |sum| are counted with a sorted
    search. The sign-flip distribution is symmetric, so twice the upper tail is the two-sided p.
    """
    d = np.atleast_2d(np.asarray(differences, dtype=float))
    sims, n = d.shape
    if n < 2:
        return np.ones(sims)
    if n > MAX_SEEDS:
        raise ValueError(f"exact_sign_flip_p: enumerates 2**(n/2) patterns per half, at most "
                         f"{MAX_SEEDS} seeds, got {n}")
    half = n // 2

    def signed_sums(cols: np.ndarray) -> np.ndarray:  # (sims, 2**k): every sign pattern's sum
        k = cols.shape[1]
        signs = 1.0 - 2.0 * ((np.arange(2**k)[:, None] >> np.arange(k)) & 1)
        return cols @ signs.T

    a = signed_sums(np.abs(d[:, :half]))
    b = np.sort(signed_sums(np.abs(d[:, half:])), axis=1)
    observed = np.abs(d.sum(axis=1))
    tol = 1e-9 * np.maximum(observed, 1.0)  # a pattern that ties the observed sum counts as extreme
    need = (observed - tol)[:, None] - a  # the second half must reach this
    counts = np.array([b.shape[1] - np.searchsorted(b[i], need[i], side="left") for i in range(sims)])
    upper = counts.sum(axis=1) / 2.0**n
    return np.minimum(1.0, 2.0 * upper)


def _t_interval_inside(d: np.ndarray, confidence: float, margin: float) -> np.ndarray:
    from scipy.stats import t

    n = d.shape[1]
    half = t.ppf(0.5 + confidence / 2, n - 1) * d.std(axis=1, ddof=1) / math.sqrt(n)
    mean = d.mean(axis=1)
    return (mean - half > -margin) & (mean + half < margin)


def simulate_differences(n_seeds: int, *, effect: float, base: float, seed_sd: float, trials: int,
                         n_sims: int, rng: np.random.Generator, correlation: float = 0.0) -> np.ndarray:
    """Per-seed differences a - b in points (n_sims x n_seeds) of simulated studies.

    Method b's seed rates are ``base - effect/2``, a's ``base + effect/2`` (points), each seed
    moved by a normal draw of SD ``seed_sd`` (``correlation`` between the two arms of one seed),
    clipped to [0, 100], then scored on ``trials`` binomial trials.
    """
    z1 = rng.standard_normal((n_sims, n_seeds))
    z2 = correlation * z1 + math.sqrt(1.0 - correlation**2) * rng.standard_normal((n_sims, n_seeds))
    rate_a = np.clip((base + effect / 2 + seed_sd * z1) / 100.0, 0.0, 1.0)
    rate_b = np.clip((base - effect / 2 + seed_sd * z2) / 100.0, 0.0, 1.0)
    return 100.0 * (rng.binomial(trials, rate_a) - rng.binomial(trials, rate_b)) / trials


@dataclass(frozen=True)
class Design:
    """What a power figure assumes (points of full-task success; ``alpha`` per contrast)."""

    seed_sd: float
    base: float = 50.0
    trials: int = 72
    alpha: float = 0.05
    margin: float = 10.0
    correlation: float = 0.0

    def __post_init__(self):
        if not self.seed_sd >= 0:
            raise ValueError(f"Design: seed_sd must be >= 0 points, got {self.seed_sd}")
        if not 0 <= self.base <= 100:
            raise ValueError(f"Design: base must be a success rate in [0, 100] points, got {self.base}")
        if self.trials < 1:
            raise ValueError(f"Design: trials must be >= 1, got {self.trials}")
        if not 0 < self.alpha < 0.5:
            raise ValueError(f"Design: alpha must be in (0, 0.5), got {self.alpha}")
        if not self.margin > 0:
            raise ValueError(f"Design: margin must be positive, got {self.margin}")
        if not -1 <= self.correlation <= 1:
            raise ValueError(f"Design: correlation must be in [-1, 1], got {self.correlation}")


def power(n_seeds: int, effect: float, design: Design, *, kind: str = "detect", n_sims: int = 2000,
          key: str = "power") -> float:
    """The fraction of ``n_sims`` simulated studies that give the wanted answer (see module doc).
    Reproducible: the simulations draw from a generator keyed by ``key``, ``kind`` and ``n_seeds``."""
    if kind not in KINDS:
        raise ValueError(f"power: kind must be one of {KINDS}, got {kind!r}")
    if n_seeds < 2:
        raise ValueError(f"power: needs at least 2 seeds, got {n_seeds}")
    rng = random_generator(f"{key}/{kind}/{n_seeds}/{effect}")
    d = simulate_differences(n_seeds, effect=effect, base=design.base, seed_sd=design.seed_sd,
                             trials=design.trials, n_sims=n_sims, rng=rng,
                             correlation=design.correlation)
    if kind == "detect":
        per_chunk = max(1, 2**22 // 2 ** (n_seeds - n_seeds // 2))  # ~32 MB of sums at a time
        hits = np.concatenate([exact_sign_flip_p(d[i:i + per_chunk]) < design.alpha
                               for i in range(0, n_sims, per_chunk)])
    else:
        hits = _t_interval_inside(d, 1 - 2 * design.alpha, design.margin)
    return float(np.mean(hits))


def seeds_needed(effect: float, design: Design, *, kind: str = "detect", target: float = 0.8,
                 max_seeds: int = MAX_SEEDS, n_sims: int = 2000) -> tuple[int | None, dict[int, float]]:
    """The fewest seeds whose :func:`power` reaches ``target``, and the power at each count tried
    (None when ``max_seeds`` do not reach it)."""
    if not 0 < target < 1:
        raise ValueError(f"seeds_needed: target must be in (0, 1), got {target}")
    tried: dict[int, float] = {}
    for n in range(2, max_seeds + 1):
        tried[n] = power(n, effect, design, kind=kind, n_sims=n_sims)
        if tried[n] >= target:
            return n, tried
    return None, tried


@dataclass(frozen=True)
class SeedSpread:
    """Between-seed spread pooled over settings run at 2+ seeds (points)."""

    settings: int
    dof: int
    observed_sd: float     # pooled SD of the per-seed success within a setting
    binomial_sd: float     # the part the trials alone explain, at the observed rates
    seed_sd: float         # sqrt(observed^2 - binomial^2), floored at 0
    seed_sd_upper80: float  # one-sided 80 % upper bound (chi-square on the pooled dof)


def seed_sd_from_pairs(groups: Sequence[Sequence[tuple[float, int]]]) -> SeedSpread:
    """Pool the within-setting variance of per-seed success (each group: one setting's seeds as
    (success in points, trials)) and take out the mean binomial variance p(1-p)/n."""
    from scipy.stats import chi2

    groups = [list(g) for g in groups if len(g) >= 2]
    if not groups:
        raise ValueError("seed_sd_from_pairs: needs at least one setting with 2 or more seeds")
    ss = 0.0
    dof = 0
    binom = []
    for g in groups:
        x = np.array([s for s, _ in g], dtype=float)
        ss += float(((x - x.mean()) ** 2).sum())
        dof += len(x) - 1
        binom += [s * (100.0 - s) / n for s, n in g]
    observed_var = ss / dof
    binomial_var = float(np.mean(binom))
    seed_var = max(0.0, observed_var - binomial_var)
    upper_var = max(0.0, ss / chi2.ppf(0.2, dof) - binomial_var)
    return SeedSpread(settings=len(groups), dof=dof, observed_sd=math.sqrt(observed_var),
                      binomial_sd=math.sqrt(binomial_var), seed_sd=math.sqrt(seed_var),
                      seed_sd_upper80=math.sqrt(upper_var))
