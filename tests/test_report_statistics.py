"""Statistics over seeds on inputs with hand-computed answers."""

import math

import numpy as np
import pytest

from dabi_exp.report.statistics import (
    holm,
    paired_two_level_bootstrap,
    random_generator,
    seeds_to_resolve,
    sign_flip_test,
    smallest_holm_p,
    smallest_sign_flip_p,
    two_level_bootstrap,
)

# ----------------------------------------------------------------- sign-flip test


@pytest.mark.parametrize("diffs", [[10] * 6, [1, 2, 3, 4, 5, 6], [-3.5] * 6])
def test_six_seeds_all_favouring_one_method_give_2_over_64(diffs):
    # of the 64 sign patterns only "all as observed" reaches the observed mean: one-sided 1/64
    p, exact = sign_flip_test(diffs)
    assert exact and p == pytest.approx(2 / 64) == 0.03125


def test_one_seed_against_the_rest():
    # |d| = 1..6, the smallest one negative: observed sum 19; sums >= 19 need the negated set to
    # sum to <= 1, i.e. {} or {1}: 2 of 64 one-sided, 4/64 two-sided
    assert sign_flip_test([6, 5, 4, 3, 2, -1])[0] == pytest.approx(4 / 64)


def test_ties_and_zero_differences():
    # zeros flip to themselves: only the 3 nonzero signs matter, 8 of 64 patterns reach 5 -> 2*8/64
    assert sign_flip_test([10, 10, 10, 0, 0, 0])[0] == pytest.approx(0.25)
    # equal magnitudes, one negative: patterns with at most one negative sign reach the observed
    # sum (1 + 6 = 7 of 64), two-sided 14/64
    assert sign_flip_test([5, 5, 5, 5, 5, -5])[0] == pytest.approx(14 / 64)
    assert sign_flip_test([0.0] * 6)[0] == 1.0
    # floating ties (0.1 + 0.2 vs 0.3) must still count as reaching the observed value
    assert sign_flip_test([1 / 3, 1 / 3, 1 / 3, 0.1 + 0.2, 0.3, 0.3])[0] == pytest.approx(2 / 64)


def test_small_n():
    assert sign_flip_test([7.5]) == (1.0, True)  # both patterns give the same |mean|
    p, exact = sign_flip_test([])
    assert math.isnan(p) and exact
    assert sign_flip_test([20, 40])[0] == pytest.approx(0.5)  # 2 seeds: 2/4, the smallest p


def test_the_floor_is_what_the_test_gives_when_every_seed_agrees():
    for n in (2, 3, 6, 10):
        assert smallest_sign_flip_p(n) == pytest.approx(sign_flip_test(list(range(1, n + 1)))[0])
        assert smallest_sign_flip_p(n) == 2 / 2**n
    assert smallest_sign_flip_p(1) == smallest_sign_flip_p(0) == 1.0
    assert smallest_sign_flip_p(25) == pytest.approx(2 / 100_001)  # sampled: 2 / (B + 1)


def test_holm_floor_and_the_seeds_it_takes():
    # 6 methods -> 15 pairs: Holm scales the best p by 15, so 6 seeds cannot reach 0.05
    assert smallest_holm_p(6, 15) == pytest.approx(15 * 2 / 64) == pytest.approx(0.46875)
    assert holm([2 / 64] + [0.5] * 14)[0] == pytest.approx(smallest_holm_p(6, 15))
    assert seeds_to_resolve(15) == 10  # 15 x 2/1024 = 0.029; 15 x 2/512 = 0.059
    assert seeds_to_resolve(10) == 9 and seeds_to_resolve(3) == 7 and seeds_to_resolve(1) == 6
    assert smallest_holm_p(2, 1) == 0.5 and smallest_holm_p(3, 15) == 1.0  # capped
    assert seeds_to_resolve(15, alpha=1e-9) is None  # beyond the exact test's 20 seeds
    with pytest.raises(ValueError, match="n_pairs"):
        smallest_holm_p(6, 0)


def test_sampling_beyond_twenty_seeds_is_reproducible_and_close_to_exact():
    diffs = [5.0, 5.0] + [0.0] * 23  # 25 seeds: sampled; exact answer 2 * (1/4) = 0.5
    p1, exact = sign_flip_test(diffs, rng=random_generator("k"))
    p2, _ = sign_flip_test(diffs, rng=random_generator("k"))
    assert not exact and p1 == p2
    assert p1 == pytest.approx(0.5, abs=0.02)
    assert sign_flip_test(diffs)[0] == sign_flip_test(diffs)[0]  # default generator is seeded too
    # sampling forced on 6 seeds approaches the exact 2/64 (scipy's (count+1)/(B+1) is conservative)
    p, exact = sign_flip_test([10] * 6, max_exact=4, n_resamples=100_000, rng=random_generator("s"))
    assert not exact and p == pytest.approx(2 / 64, abs=0.003)


def test_bad_differences_are_refused():
    with pytest.raises(ValueError, match="finite"):
        sign_flip_test([1.0, float("nan")])


# ----------------------------------------------------------------- Holm


def test_holm_hand_computed():
    assert holm([2 / 64] * 3) == pytest.approx([0.09375] * 3)
    # sorted 0.01, 0.03, 0.04 -> 3*0.01, 2*0.03, max(0.06, 1*0.04); back in input order
    assert holm([0.01, 0.04, 0.03]) == pytest.approx([0.03, 0.06, 0.06])
    assert holm([0.6, 0.7]) == [1.0, 1.0]  # capped at 1, monotone
    out = holm([0.01, math.nan, 0.04])  # nan is not part of the family (m = 2)
    assert out[0] == pytest.approx(0.02) and math.isnan(out[1]) and out[2] == pytest.approx(0.04)
    assert holm([]) == []


# ----------------------------------------------------------------- bootstrap


def test_outer_level_resamples_seeds():
    # 10 seeds, half at 0 %, half at 100 %, no spread within a seed: the mean of a resample is
    # 10 * Binomial(10, 1/2) %, whose 2.5 % / 97.5 % quantiles are 2 and 8 successes
    k = [0] * 5 + [10] * 5
    lo, hi = two_level_bootstrap(k, [10] * 10, rng=random_generator("outer"))
    assert (lo, hi) == (20.0, 80.0)


def test_inner_level_resamples_trials():
    # 2 identical seeds at 5/10: only the trials vary; the mean is Binomial(20, 1/2) / 20, whose
    # 2.5 % / 97.5 % quantiles are 6 and 14 -> 30 % and 70 %
    lo, hi = two_level_bootstrap([5, 5], [10, 10], rng=random_generator("inner"))
    assert (lo, hi) == (30.0, 70.0)


def test_bootstrap_edges_and_reproducibility():
    assert two_level_bootstrap([0, 0, 0], [8, 8, 8], rng=random_generator("z")) == (0.0, 0.0)
    assert two_level_bootstrap([8, 8], [8, 8], rng=random_generator("z")) == (100.0, 100.0)
    lo, hi = two_level_bootstrap([3], [8], rng=random_generator("z"))  # one seed: no seed spread
    assert math.isnan(lo) and math.isnan(hi)
    args = ([21, 1, 12, 30], [40, 40, 40, 40])
    a = two_level_bootstrap(*args, rng=random_generator("m"))
    assert a == two_level_bootstrap(*args, rng=random_generator("m"))
    assert a[0] < np.mean([52.5, 2.5, 30, 75]) < a[1]
    with pytest.raises(ValueError, match="successes <= trials"):
        two_level_bootstrap([5], [4], rng=random_generator("z"))


def test_paired_bootstrap_keeps_the_pairs():
    # a and b swing together from seed to seed; paired, the difference never changes
    a = [0, 10, 0, 10, 0, 10]
    b = [0, 10, 0, 10, 0, 10]
    n = [10] * 6
    assert paired_two_level_bootstrap(a, n, b, n, rng=random_generator("p")) == (0.0, 0.0)
    assert paired_two_level_bootstrap([10] * 3, [10] * 3, [0] * 3, [10] * 3,
                                      rng=random_generator("p")) == (100.0, 100.0)
    lo, hi = paired_two_level_bootstrap([1], [2], [0], [2], rng=random_generator("p"))
    assert math.isnan(lo) and math.isnan(hi)
    with pytest.raises(ValueError, match="same order"):
        paired_two_level_bootstrap([1, 2], [2, 2], [0], [2], rng=random_generator("p"))
