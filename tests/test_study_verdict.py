"""The second study's analysis (docs/results/study/PLAN.md): the primary family with Holm and the
plan's decisions, the minimum detectable difference, and the CMH test stratified by seed."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np
import pytest
from scipy.stats import chi2_contingency

from dabi_exp.study.study_verdict import (PRIMARY, cmh_for, cmh_test, minimum_detectable_difference,
                                           primary_family)

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "scripts"))
import study_verdict  # noqa: E402


def test_cmh_of_one_stratum_is_pearsons_chi_square_scaled_and_the_odds_ratio_is_ad_over_bc():
    a, n_a, c, n_b = 30, 72, 18, 72
    chi2, _, _, _ = chi2_contingency([[a, n_a - a], [c, n_b - c]], correction=False)
    n = n_a + n_b
    r = cmh_test([(a, n_a, c, n_b)])
    assert r.statistic == pytest.approx(chi2 * (n - 1) / n)
    assert r.odds_ratio == pytest.approx(a * (n_b - c) / ((n_a - a) * c))
    assert r.ci95[0] < r.odds_ratio < r.ci95[1]


def test_cmh_pools_strata_and_refuses_impossible_counts():
    same = cmh_test([(20, 72, 20, 72)] * 6)
    assert same.statistic == pytest.approx(0.0) and same.p == pytest.approx(1.0) and same.odds_ratio == pytest.approx(1.0)
    apart = cmh_test([(40, 72, 20, 72)] * 6)
    assert apart.p < 1e-6 and apart.odds_ratio > 2
    with pytest.raises(ValueError, match="stratum 1 has successes outside"):
        cmh_test([(1, 72, 2, 72), (80, 72, 2, 72)])
    with pytest.raises(ValueError, match="no stratum"):
        cmh_test([(0, 0, 0, 1)])
    with pytest.raises(ValueError, match="share no seed"):
        cmh_for({"dabi": {0: (1, 72)}, "forward": {1: (1, 72)}}, "dabi", "forward")


def arms(dabi_shift: float, noise_sd: float, seeds: int = 12, rng_seed: int = 0) -> dict:
    rng = np.random.default_rng(rng_seed)
    base = 30 + 3 * rng.standard_normal(seeds)
    return {"downsample": {s: float(base[s] + noise_sd * rng.standard_normal()) for s in range(seeds)},
            "forward": {s: float(base[s] + noise_sd * rng.standard_normal()) for s in range(seeds)},
            "dabi": {s: float(base[s] + dabi_shift + noise_sd * rng.standard_normal()) for s in range(seeds)}}


def test_a_clear_gain_is_better_after_holm_and_the_holm_p_is_at_least_the_raw_one():
    fam = {r.name: r for r in primary_family(arms(20.0, 1.0))}
    assert [r for r in fam] == [f"{a} - {b}" for a, b in PRIMARY]
    assert fam["dabi - forward"].decision == "better" and fam["dabi - downsample"].decision == "better"
    for r in fam.values():
        assert r.p_holm >= r.contrast.p_sign_flip
    assert fam["dabi - forward"].p_holm == pytest.approx(3 * 2 / 4096)  # all 12 seeds agree: the smallest p, x 3


def test_equal_arms_are_equivalent_and_noisy_ones_unresolved_with_a_detectable_difference():
    fam = {r.name: r for r in primary_family(arms(0.0, 1.0))}
    assert fam["dabi - forward"].decision == "equivalent" and fam["dabi - forward"].minimum_detectable is None
    noisy = {r.name: r for r in primary_family(arms(0.0, 25.0, seeds=4), n_sims=400)}
    row = noisy["dabi - forward"]
    assert row.decision == "not resolved"
    assert row.minimum_detectable is None or row.minimum_detectable > 10


def test_the_minimum_detectable_difference_shrinks_with_seeds_and_grows_with_spread():
    few = minimum_detectable_difference(6, 10.0, 0.05, n_sims=500)
    many = minimum_detectable_difference(12, 10.0, 0.05, n_sims=500)
    wide = minimum_detectable_difference(12, 20.0, 0.05, n_sims=500)
    assert many < few and many < wide
    # with 4 seeds no p reaches 0.05/3 (the smallest is 2/16): nothing is detectable
    assert minimum_detectable_difference(4, 1.0, 0.05 / 3, n_sims=200) is None
    with pytest.raises(ValueError, match="at least 2 seeds"):
        minimum_detectable_difference(1, 1.0, 0.05)


def test_a_family_with_a_missing_method_is_refused():
    with pytest.raises(ValueError, match="no runs of downsample"):
        primary_family({"dabi": {0: 1.0, 1: 2.0}, "forward": {0: 1.0, 1: 2.0}})


def test_the_script_analyses_an_archived_study_and_writes_json(tmp_path, capsys):
    first = ROOT / "docs" / "results" / "study" / "first" / "table2_equal" / "runs"
    out = tmp_path / "verdict.json"
    assert study_verdict.main([str(first), "--out", str(out)]) == 0
    text = capsys.readouterr().out
    assert "dabi - forward:" in text and "Holm p" in text and "noise - dabi: CMH" in text
    report = json.loads(out.read_text())
    assert [r["name"] for r in report["primary"]] == ["dabi - forward", "dabi - downsample", "forward - downsample"]
    assert all(r["decision"] in ("better", "worse", "equivalent", "not resolved") for r in report["primary"])
    # a family of one, as the timing study runs it
    assert study_verdict.main([str(first), "--contrast", "nearest", "dabi"]) == 0
    assert "nearest - dabi:" in capsys.readouterr().out


def test_the_script_exits_2_when_a_method_of_the_family_is_missing(tmp_path, capsys):
    first = ROOT / "docs" / "results" / "study" / "first" / "table2_equal" / "runs"
    assert study_verdict.main([str(first), "--contrast", "nearest", "no_such_method"]) == 2
    assert "needs 2+ seeds" in capsys.readouterr().err


def test_the_script_draws_the_family_as_a_png_and_refuses_another_suffix(tmp_path, capsys):
    first = ROOT / "docs" / "results" / "study" / "first" / "table2_equal" / "runs"
    png = tmp_path / "verdict.png"
    assert study_verdict.main([str(first), "--plot", str(png)]) == 0
    assert f"wrote {png}" in capsys.readouterr().out
    data = png.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n"
    height_three = int.from_bytes(data[20:24], "big")  # IHDR: width, then height
    one = tmp_path / "one.png"
    assert study_verdict.main([str(first), "--contrast", "dabi", "forward", "--plot", str(one)]) == 0
    assert int.from_bytes(one.read_bytes()[20:24], "big") < height_three  # a row per contrast
    with pytest.raises(SystemExit):
        study_verdict.main([str(first), "--plot", str(tmp_path / "verdict.svg")])
    assert "give a path ending in .png" in capsys.readouterr().err
    assert not (tmp_path / "verdict.svg").exists()


def test_the_contrast_plot_refuses_an_empty_family_and_a_bad_margin():
    from dabi_exp.study.contrast_plot import render_contrast_plot

    rows = primary_family({"dabi": {0: 30.0, 1: 40.0, 2: 35.0}, "forward": {0: 20.0, 1: 25.0, 2: 30.0},
                           "downsample": {0: 10.0, 1: 20.0, 2: 15.0}})
    assert render_contrast_plot(rows, 10.0)[:4] == b"\x89PNG"
    with pytest.raises(ValueError, match="no contrasts"):
        render_contrast_plot([], 10.0)
    with pytest.raises(ValueError, match="margin must be positive"):
        render_contrast_plot(rows, 0.0)
