"""The second study's analysis as its plan fixes it (docs/results/study/PLAN.md).

Per protocol, a **primary family** of paired contrasts over training seeds (dabi − forward,
dabi − downsample, forward − downsample): each one's mean difference with its 95 % t-interval,
the exact sign-flip p, the p Holm-adjusted over the family, and the decision the plan's rule gives
(``better`` / ``worse`` at Holm-adjusted p < alpha; ``equivalent`` when the 90 % t-interval lies
inside ±margin; else ``not resolved``, with the minimum detectable difference the seeds achieved).

Secondary, labelled as such: the Cochran–Mantel–Haenszel test stratified by seed, a trial-level
check of the same contrast (one 2x2 table per seed: arm x trial success).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import asdict, dataclass

import numpy as np

from dabi_exp.study.power import exact_sign_flip_p
from dabi_exp.study.seed_contrast import SeedContrast, seed_contrast
from dabi_exp.report.statistics import holm, random_generator

PRIMARY = (("dabi", "forward"), ("dabi", "downsample"), ("forward", "downsample"))


@dataclass(frozen=True)
class FamilyRow:
    """One contrast of the primary family, with the family's adjustment and the plan's decision."""

    a: str
    b: str
    contrast: SeedContrast  # its own decision uses the raw p; `decision` below uses the Holm one
    p_holm: float
    decision: str
    minimum_detectable: float | None  # points; only for `not resolved` (None: beyond 100 points)

    @property
    def name(self) -> str:
        return f"{self.a} - {self.b}"

    def as_dict(self) -> dict:
        out = asdict(self)
        out["name"] = self.name
        return out


def minimum_detectable_difference(n_seeds: int, paired_sd: float, alpha: float, *,
                                  power_target: float = 0.8, n_sims: int = 2000,
                                  step: float = 0.5) -> float | None:
    """The smallest true mean difference (points, on a ``step`` grid) that ``n_seeds`` paired seeds
    with differences spread ``paired_sd`` detect at exact sign-flip p < ``alpha`` in
    ``power_target`` of simulated studies; None if not even 100 points would."""
    if n_seeds < 2:
        raise ValueError(f"minimum_detectable_difference: needs at least 2 seeds, got {n_seeds}")
    if not paired_sd >= 0:
        raise ValueError(f"minimum_detectable_difference: paired_sd must be >= 0, got {paired_sd}")
    rng = random_generator(f"mdd/{n_seeds}/{paired_sd:.6f}/{alpha}")
    noise = rng.standard_normal((n_sims, n_seeds)) * paired_sd  # common random numbers for every effect
    for effect in np.arange(step, 100.0 + step / 2, step):
        if np.mean(exact_sign_flip_p(noise + effect) < alpha) >= power_target:
            return float(effect)
    return None


def primary_family(per_seed: Mapping[str, Mapping[int, float]],
                   contrasts: Sequence[tuple[str, str]] = PRIMARY, *, margin: float = 10.0,
                   alpha: float = 0.05, n_sims: int = 2000) -> list[FamilyRow]:
    """The plan's primary analysis of ``per_seed`` (method -> seed -> full-task success, points)."""
    missing = sorted({m for pair in contrasts for m in pair} - set(per_seed))
    if missing:
        raise ValueError(f"primary_family: no runs of {', '.join(missing)} (have {', '.join(sorted(per_seed))})")
    rows = [seed_contrast(per_seed[a], per_seed[b], margin=margin, alpha=alpha) for a, b in contrasts]
    adjusted = holm([c.p_sign_flip for c in rows])
    family = []
    for (a, b), c, p in zip(contrasts, rows, adjusted):
        mdd = None
        if p < alpha:
            decision = "better" if c.mean > 0 else "worse"
        elif c.ci90 is not None and -margin < c.ci90[0] and c.ci90[1] < margin:
            decision = "equivalent"
        else:
            decision = "not resolved"
            mdd = minimum_detectable_difference(len(c.seeds), c.sd or 0.0, alpha / len(contrasts),
                                                n_sims=n_sims)
        family.append(FamilyRow(a=a, b=b, contrast=c, p_holm=float(p), decision=decision,
                                minimum_detectable=mdd))
    return family


@dataclass(frozen=True)
class CMHResult:
    strata: int
    statistic: float | None  # chi-square, 1 degree of freedom, no continuity correction
    p: float
    odds_ratio: float | None  # Mantel–Haenszel common odds ratio of success, a against b
    ci95: tuple[float, float] | None  # Robins–Breslow–Greenland interval

    def as_dict(self) -> dict:
        return asdict(self)


def cmh_test(strata: Sequence[tuple[int, int, int, int]]) -> CMHResult:
    """Cochran–Mantel–Haenszel test over 2x2 tables given per stratum as
    ``(a_successes, a_trials, b_successes, b_trials)``.

    Written here because scipy has no stratified 2x2 test and statsmodels (whose StratifiedTable
    does this) would be a heavy dependency for these few sums.
    """
    num = var = 0.0
    r_sum = s_sum = pr = ps_qr = qs = 0.0
    used = 0
    for k, (a_s, a_n, b_s, b_n) in enumerate(strata):
        if not (0 <= a_s <= a_n and 0 <= b_s <= b_n):
            raise ValueError(f"cmh_test: stratum {k} has successes outside 0..trials: {(a_s, a_n, b_s, b_n)}")
        a, b, c, d = float(a_s), float(a_n - a_s), float(b_s), float(b_n - b_s)
        n = a + b + c + d
        if n < 2:
            continue
        used += 1
        num += a - (a + b) * (a + c) / n
        var += (a + b) * (c + d) * (a + c) * (b + d) / (n * n * (n - 1))
        r, s = a * d / n, b * c / n
        p_, q_ = (a + d) / n, (b + c) / n
        r_sum, s_sum = r_sum + r, s_sum + s
        pr, ps_qr, qs = pr + p_ * r, ps_qr + p_ * s + q_ * r, qs + q_ * s
    if used == 0:
        raise ValueError("cmh_test: no stratum with 2 or more trials")
    from scipy.stats import chi2

    statistic = num * num / var if var > 0 else None
    p = float(chi2.sf(statistic, 1)) if statistic is not None else 1.0
    odds = ci = None
    if r_sum > 0 and s_sum > 0:
        odds = r_sum / s_sum
        se = math.sqrt(pr / (2 * r_sum**2) + ps_qr / (2 * r_sum * s_sum) + qs / (2 * s_sum**2))
        ci = (odds * math.exp(-1.959963984540054 * se), odds * math.exp(1.959963984540054 * se))
    elif r_sum > 0:
        odds = math.inf
    elif s_sum > 0:
        odds = 0.0
    return CMHResult(strata=used, statistic=statistic, p=p, odds_ratio=odds, ci95=ci)


def cmh_for(counts: Mapping[str, Mapping[int, tuple[int, int]]], a: str, b: str) -> CMHResult:
    """The CMH test of ``a`` against ``b`` over the seeds both have (counts: method -> seed ->
    (successes, trials))."""
    seeds = sorted(set(counts.get(a, {})) & set(counts.get(b, {})))
    if not seeds:
        raise ValueError(f"cmh_for: {a} and {b} share no seed")
    return cmh_test([(*counts[a][s], *counts[b][s]) for s in seeds])
