"""The study plan's power analysis: the fast exact sign-flip p, the simulated power, and the
seed spread estimated from calibration runs."""

from __future__ import annotations

import importlib.util
import math
from pathlib import Path

import numpy as np
import pytest

from dabi_exp.study.power import (
    Design,
    exact_sign_flip_p,
    power,
    seed_sd_from_pairs,
    seeds_needed,
    simulate_differences,
)
from dabi_exp.report.statistics import sign_flip_test

ROOT = Path(__file__).resolve().parents[1]


@pytest.mark.parametrize("n", [2, 3, 4, 6, 7, 9, 12])
def test_exact_p_matches_the_studys_sign_flip_test(n):
    rng = np.random.default_rng(n)
    rows = np.round(rng.normal(4.0, 10.0, size=(6, n)))  # whole points: ties and zeros happen
    rows[0, 0] = 0.0
    rows[1] = np.abs(rows[1]) + 1  # every seed one way: the smallest p there is
    ours = exact_sign_flip_p(rows)
    for row, p in zip(rows, ours):
        assert p == pytest.approx(sign_flip_test(row)[0], abs=1e-12)
    assert ours[1] == pytest.approx(2.0 / 2**n)


def test_exact_p_refuses_more_seeds_than_it_can_enumerate():
    with pytest.raises(ValueError, match="at most 32 seeds"):
        exact_sign_flip_p(np.ones((1, 33)))


def test_no_effect_rejects_at_most_alpha_and_a_large_effect_nearly_always():
    design = Design(seed_sd=3.0, base=50.0, trials=72, alpha=0.05)
    assert power(10, 0.0, design, n_sims=2000) <= 0.05 + 0.015  # the test's size, within MC error
    assert power(10, 40.0, design, n_sims=500) > 0.99
    small, large = power(6, 10.0, design, n_sims=1000), power(16, 10.0, design, n_sims=1000)
    assert small < large


def test_power_is_reproducible_and_keyed():
    design = Design(seed_sd=5.0)
    assert power(8, 10.0, design, n_sims=300) == power(8, 10.0, design, n_sims=300)


def test_equivalence_needs_a_spread_smaller_than_the_margin():
    tight = Design(seed_sd=0.0, base=50.0, trials=1000, margin=10.0)
    wide = Design(seed_sd=40.0, base=50.0, trials=72, margin=10.0)
    assert power(8, 0.0, tight, kind="equivalence", n_sims=500) > 0.99
    assert power(8, 0.0, wide, kind="equivalence", n_sims=500) < 0.05


def test_seeds_needed_stops_at_the_first_count_reaching_the_target():
    design = Design(seed_sd=2.0, alpha=0.05)
    n, tried = seeds_needed(20.0, design, n_sims=400, max_seeds=20)
    assert n is not None and tried[n] >= 0.8 and all(tried[k] < 0.8 for k in tried if k < n)
    none, tried = seeds_needed(1.0, Design(seed_sd=30.0), n_sims=100, max_seeds=4)
    assert none is None and sorted(tried) == [2, 3, 4]


def test_simulated_differences_have_the_two_level_spread():
    rng = np.random.default_rng(0)
    d = simulate_differences(4, effect=10.0, base=50.0, seed_sd=5.0, trials=100, n_sims=20000, rng=rng)
    assert d.mean() == pytest.approx(10.0, abs=0.3)
    # two arms, each seed SD 5 and binomial SD 5 at 50 % of 100 trials
    assert d.std() == pytest.approx(math.sqrt(2 * (25 + 25)), rel=0.05)


def test_seed_sd_takes_the_binomial_part_out():
    # one setting, two seeds 40 and 60 % at 100 trials: observed variance 200, binomial 24
    spread = seed_sd_from_pairs([[(40.0, 100), (60.0, 100)], [(10.0, 100)]])
    assert spread.settings == 1 and spread.dof == 1
    assert spread.observed_sd == pytest.approx(math.sqrt(200.0))
    assert spread.binomial_sd == pytest.approx(math.sqrt(24.0))
    assert spread.seed_sd == pytest.approx(math.sqrt(176.0))
    assert spread.seed_sd_upper80 > spread.seed_sd
    same = seed_sd_from_pairs([[(50.0, 72), (50.0, 72)]])
    assert same.seed_sd == 0.0  # floored: no spread beyond the trials


def test_bad_inputs_are_named():
    with pytest.raises(ValueError, match="at least one setting with 2"):
        seed_sd_from_pairs([[(50.0, 72)]])
    with pytest.raises(ValueError, match="seed_sd"):
        Design(seed_sd=-1.0)
    with pytest.raises(ValueError, match="base"):
        Design(seed_sd=1.0, base=120.0)
    with pytest.raises(ValueError, match="kind"):
        power(4, 10.0, Design(seed_sd=1.0), kind="bogus")
    with pytest.raises(ValueError, match="at least 2 seeds"):
        power(1, 10.0, Design(seed_sd=1.0))


def _script():
    spec = importlib.util.spec_from_file_location("power_analysis", ROOT / "scripts" / "power_analysis.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_the_script_pools_the_committed_calibration_pairs():
    groups = _script().seed_groups(ROOT / "docs" / "results" / "calibration" / "runs", 72)
    # each 72-trial setting run at two seeds is one group; replay and 24-trial runs are left out
    assert all(len(v) == 2 for v in groups.values()) and len(groups) >= 7
    wrist = [v for k, v in groups.items() if k.endswith("source.scene.gripper_cam_tilt_deg=20.0")
             and "trainer.max_steps=12000" in k]
    assert sorted(r for r, _, _ in wrist[0]) == ["see_wrist_12k_s0", "see_wrist_12k_s1"]
    assert sorted(round(s, 1) for _, s, _ in wrist[0]) == [22.2, 34.7]


def test_the_script_refuses_a_dir_without_pairs(tmp_path, capsys):
    assert _script().main([str(tmp_path)]) == 2
    assert "no setting" in capsys.readouterr().err
