"""The planned single contrast over seeds (dabi_exp.study.seed_contrast) and its decision rule."""

import math

import pytest
from scipy import stats

from dabi_exp.study.seed_contrast import seed_contrast


def test_six_seeds_all_favouring_a_is_better_with_the_t_interval():
    a = {s: 60.0 + s for s in range(6)}
    b = {s: 40.0 + 2 * s for s in range(6)}
    c = seed_contrast(a, b)
    d = [20.0 - s for s in range(6)]
    assert c.differences == d
    assert c.mean == pytest.approx(sum(d) / 6)
    assert c.p_sign_flip == pytest.approx(2 / 64)
    half = stats.t.ppf(0.975, 5) * stats.tstd(d) / math.sqrt(6)
    assert c.ci95 == pytest.approx((c.mean - half, c.mean + half))
    assert c.decision == "better"
    assert seed_contrast(b, a).decision == "worse"


def test_small_agreeing_differences_are_equivalent_and_a_wide_spread_is_not_resolved():
    tight = seed_contrast({s: 50.0 + (1 if s % 2 else -1) for s in range(6)}, {s: 50.0 for s in range(6)})
    assert tight.decision == "equivalent"
    assert -10 < tight.ci90[0] and tight.ci90[1] < 10
    wide = seed_contrast({0: 80.0, 1: 20.0, 2: 70.0, 3: 30.0, 4: 75.0, 5: 25.0}, {s: 50.0 for s in range(6)})
    assert wide.decision == "not resolved"
    # a margin wide enough makes the same spread an equivalence
    assert seed_contrast({0: 80.0, 1: 20.0, 2: 70.0, 3: 30.0, 4: 75.0, 5: 25.0},
                         {s: 50.0 for s in range(6)}, margin=60).decision == "equivalent"


def test_only_shared_seeds_are_paired_and_too_few_are_refused():
    c = seed_contrast({0: 50.0, 1: 40.0, 2: 30.0}, {1: 30.0, 2: 30.0, 7: 90.0})
    assert c.seeds == [1, 2] and c.differences == [10.0, 0.0]
    with pytest.raises(ValueError, match="at least 2 seeds in both arms"):
        seed_contrast({0: 50.0, 1: 40.0}, {1: 30.0})
    with pytest.raises(ValueError, match="margin"):
        seed_contrast({0: 1.0, 1: 2.0}, {0: 1.0, 1: 2.0}, margin=0)
