"""Statistics over training seeds: the seed is the unit of replication.

Within one seed the trials are near-copies (a deterministic policy and sim, placements shared by
every object), so pooling every trial of every seed as independent draws gives intervals far
narrower than the seed-to-seed spread. Everything here therefore resamples or permutes *seeds*:

- :func:`two_level_bootstrap` / :func:`paired_two_level_bootstrap`: percentile intervals from a
  bootstrap over seeds, then over the trials of each drawn seed;
- :func:`sign_flip_test`: the two-sided paired sign-flip permutation test over seeds
  (``scipy.stats.permutation_test``, exact up to :data:`MAX_EXACT_SEEDS` seeds, sampled beyond);
- :func:`one_sided_fisher`: whether one pooled rate exceeds another (``scipy.stats.fisher_exact``),
  for a trained method against a floor on the same scenes, where no seed is resampled;
- :func:`holm`: Holm's step-down adjustment over a family of p-values;
- :func:`smallest_holm_p` / :func:`seeds_to_resolve`: the floor the seed count puts under those
  p-values, so a table can say in advance whether any pair can be resolved at all;
- :func:`random_generator`: reproducible generators keyed by a name (a method, a pair), so one
  method's interval does not change when another method is added to the table.

Inputs are per-seed counts: ``successes[i]`` full-task successes out of ``trials[i]`` trials of
seed i. Percentages are 0-100 (differences in points). Undefined results are ``nan``.
"""

from __future__ import annotations

import math
import zlib
from collections.abc import Sequence

import numpy as np

CONFIDENCE = 0.95
N_BOOTSTRAP = 10_000  # bootstrap resamples per interval
MAX_EXACT_SEEDS = 20  # the sign-flip test enumerates all 2**n patterns up to here
N_PERMUTATIONS = 100_000  # sampled sign patterns beyond MAX_EXACT_SEEDS
BASE_SEED = 0  # root of every generator here: the same inputs always give the same numbers
RESOLVED_BELOW = 0.05  # a paired difference is called resolved at Holm-adjusted p < this


def random_generator(key: str, base_seed: int = BASE_SEED) -> np.random.Generator:
    """A generator seeded by ``base_seed`` and a stable hash of ``key`` (e.g. the method name):
    reproducible across processes (no PYTHONHASHSEED dependence) and independent per key."""
    return np.random.default_rng(np.random.SeedSequence([int(base_seed), zlib.crc32(key.encode())]))


def _counts(successes: Sequence[int], trials: Sequence[int], what: str) -> tuple[np.ndarray, np.ndarray]:
    k = np.asarray(successes, dtype=np.int64)
    n = np.asarray(trials, dtype=np.int64)
    if k.shape != n.shape or k.ndim != 1:
        raise ValueError(f"{what}: successes and trials must be 1-d and the same length, got "
                         f"{k.shape} and {n.shape}")
    if np.any(n <= 0) or np.any(k < 0) or np.any(k > n):
        raise ValueError(f"{what}: need 0 <= successes <= trials and trials > 0 per seed, got "
                         f"successes {k.tolist()} trials {n.tolist()}")
    return k, n


def seed_percent(successes: Sequence[int], trials: Sequence[int]) -> np.ndarray:
    """Each seed's success in percent."""
    k, n = _counts(successes, trials, "seed_percent")
    return 100.0 * k / n


def _resampled_seed_percent(k: np.ndarray, n: np.ndarray, idx: np.ndarray,
                            rng: np.random.Generator) -> np.ndarray:
    """Second level: for each drawn seed, resample its trials with replacement. For binary
    outcomes the success count of such a resample is exactly Binomial(n_i, k_i / n_i), so one
    binomial draw replaces materialising every trial."""
    return 100.0 * rng.binomial(n[idx], k[idx] / n[idx]) / n[idx]


def _percentile_interval(values: np.ndarray, confidence: float) -> tuple[float, float]:
    alpha = (1.0 - confidence) / 2.0
    lo, hi = np.quantile(values, [alpha, 1.0 - alpha])
    return float(lo), float(hi)


def two_level_bootstrap(successes: Sequence[int], trials: Sequence[int], *,
                        rng: np.random.Generator, n_boot: int = N_BOOTSTRAP,
                        confidence: float = CONFIDENCE) -> tuple[float, float]:
    """Percentile interval of the mean over seeds of each seed's success %.

    Each resample draws n seeds with replacement, then resamples the trials of every drawn seed
    with replacement, and averages the seeds' success %. With fewer than 2 seeds the seed-to-seed
    spread is unknown, so the interval is (nan, nan) rather than a within-seed figure.

    Written here because scipy.stats.bootstrap resamples one level only (observations of one
    sample); it has no hierarchical (cluster-then-unit) resampling.
    """
    k, n = _counts(successes, trials, "two_level_bootstrap")
    if len(k) < 2:
        return (math.nan, math.nan)
    idx = rng.integers(0, len(k), size=(n_boot, len(k)))
    means = _resampled_seed_percent(k, n, idx, rng).mean(axis=1)
    return _percentile_interval(means, confidence)


def paired_two_level_bootstrap(successes_a: Sequence[int], trials_a: Sequence[int],
                               successes_b: Sequence[int], trials_b: Sequence[int], *,
                               rng: np.random.Generator, n_boot: int = N_BOOTSTRAP,
                               confidence: float = CONFIDENCE) -> tuple[float, float]:
    """Percentile interval of the mean over seeds of (a % - b %), seeds paired: the same seeds
    are drawn for both methods, then each method's trials are resampled within each drawn seed.
    (nan, nan) with fewer than 2 paired seeds."""
    ka, na = _counts(successes_a, trials_a, "paired_two_level_bootstrap (a)")
    kb, nb = _counts(successes_b, trials_b, "paired_two_level_bootstrap (b)")
    if len(ka) != len(kb):
        raise ValueError(f"paired_two_level_bootstrap: {len(ka)} seeds for a but {len(kb)} for b; "
                         "pass the seeds present for both, in the same order")
    if len(ka) < 2:
        return (math.nan, math.nan)
    idx = rng.integers(0, len(ka), size=(n_boot, len(ka)))
    diffs = _resampled_seed_percent(ka, na, idx, rng) - _resampled_seed_percent(kb, nb, idx, rng)
    return _percentile_interval(diffs.mean(axis=1), confidence)


def _mean_difference(x: np.ndarray, y: np.ndarray, axis: int = -1) -> np.ndarray:
    return np.mean(x - y, axis=axis)


def sign_flip_test(differences: Sequence[float], *, rng: np.random.Generator | None = None,
                   max_exact: int = MAX_EXACT_SEEDS,
                   n_resamples: int = N_PERMUTATIONS) -> tuple[float, bool]:
    """Two-sided paired sign-flip permutation test of mean(differences) == 0, over seeds.

    Returns ``(p_value, exact)``. Up to ``max_exact`` seeds all 2**n sign patterns are enumerated
    (6 seeds all favouring one method: p = 2/64); beyond that ``n_resamples`` random patterns are
    drawn from ``rng`` (seeded: the same p every time) with scipy's conservative (count+1)/(B+1).
    Two-sided p is twice the smaller one-sided p (capped at 1); zero differences flip to
    themselves, so they only dilute the test. No seeds gives nan.

    Uses scipy.stats.permutation_test (permutation_type='samples' swaps the members of each pair,
    i.e. flips the sign of each difference); scipy needs 2+ observations, so n = 1 is answered
    here: both patterns give the same |mean|, p = 1.
    """
    d = np.asarray(differences, dtype=float)
    if d.ndim != 1 or not np.all(np.isfinite(d)):
        raise ValueError(f"sign_flip_test: differences must be a 1-d list of finite numbers, got {d!r}")
    n = len(d)
    if n == 0:
        return (math.nan, True)
    if n == 1:
        return (1.0, True)
    from scipy.stats import permutation_test

    exact = n <= max_exact
    if rng is None:
        rng = random_generator("sign_flip_test")
    res = permutation_test(
        (d, np.zeros_like(d)), _mean_difference, permutation_type="samples", vectorized=True,
        n_resamples=2**n if exact else int(n_resamples), alternative="two-sided", rng=rng,
    )
    return (min(1.0, float(res.pvalue)), exact)


def one_sided_fisher(successes: int, trials: int, floor_successes: int, floor_trials: int) -> float:
    """One-sided Fisher exact p that ``successes / trials`` exceeds ``floor_successes /
    floor_trials`` (nan when either side has no trials)."""
    if not trials or not floor_trials:
        return math.nan
    from scipy.stats import fisher_exact

    table = [[successes, trials - successes], [floor_successes, floor_trials - floor_successes]]
    return float(fisher_exact(table, alternative="greater").pvalue)


def holm(p_values: Sequence[float]) -> list[float]:
    """Holm's step-down adjusted p-values, in the input order; nan entries stay nan and are not
    counted in the family size.

    Written here because scipy.stats.false_discovery_control only does Benjamini-Hochberg/-Yekutieli
    (FDR, not family-wise control) and statsmodels would be a heavy dependency for five lines.
    """
    p = [float(x) for x in p_values]
    order = sorted((i for i, x in enumerate(p) if not math.isnan(x)), key=lambda i: p[i])
    m = len(order)
    out = [math.nan] * len(p)
    running = 0.0
    for rank, i in enumerate(order):
        running = max(running, min(1.0, (m - rank) * p[i]))  # monotone in the sorted order
        out[i] = running
    return out


def smallest_sign_flip_p(n_seeds: int, *, max_exact: int = MAX_EXACT_SEEDS,
                         n_resamples: int = N_PERMUTATIONS) -> float:
    """The smallest two-sided p :func:`sign_flip_test` can return with ``n_seeds`` paired seeds:
    every seed favouring one method gives 2 of the 2**n equally likely sign patterns as extreme
    (2/64 with 6 seeds); the sampled test cannot go below 2/(B+1). 1 with fewer than 2 seeds."""
    if n_seeds < 2:
        return 1.0
    if n_seeds <= max_exact:
        return min(1.0, 2.0 / 2**n_seeds)
    return min(1.0, 2.0 / (n_resamples + 1))


def smallest_holm_p(n_seeds: int, n_pairs: int, **test_sizes: int) -> float:
    """The smallest Holm-adjusted p a family of ``n_pairs`` comparisons over ``n_seeds`` seeds can
    reach: Holm multiplies the smallest p by the family size. A design whose floor is at or above
    :data:`RESOLVED_BELOW` cannot resolve any pair, whatever the runs show."""
    if n_pairs < 1:
        raise ValueError(f"smallest_holm_p: need at least one pair, got n_pairs={n_pairs}")
    return min(1.0, n_pairs * smallest_sign_flip_p(n_seeds, **test_sizes))


def seeds_to_resolve(n_pairs: int, alpha: float = RESOLVED_BELOW, **test_sizes: int) -> int | None:
    """The fewest seeds at which a family of ``n_pairs`` comparisons can resolve its clearest pair
    (:func:`smallest_holm_p` below ``alpha``); None if no exact test up to MAX_EXACT_SEEDS seeds
    can (a family too large for the exact test)."""
    max_exact = test_sizes.get("max_exact", MAX_EXACT_SEEDS)
    for n in range(2, max_exact + 1):
        if smallest_holm_p(n, n_pairs, **test_sizes) < alpha:
            return n
    return None
