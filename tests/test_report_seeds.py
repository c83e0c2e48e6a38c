"""summary.csv / comparisons.csv and the seed-aware table2.md, from hand-made run dirs."""

import csv
import math

import pytest
from test_report_helpers import make_job, results

from dabi_exp.report.aggregate import collect
from dabi_exp.report.render import format_markdown, write_tables
from dabi_exp.report.seeds import COMPARISON_COLUMNS, FLOOR_TEST_COLUMNS, SUMMARY_COLUMNS
from dabi_exp.table import main


def run(root, method, seed, successes, trials=4, obj="foam_ball", **extra):
    """A run dir whose results have ``successes`` full-task successes out of ``trials``."""
    data = results(method, seed, {obj: [5] * successes + [2] * (trials - successes)})
    data.update(extra)
    return make_job(root, f"{method}_s{seed}", [f"augment={method}", f"seed={seed}"], data)


def read_csv(path):
    with open(path, newline="") as f:
        reader = csv.DictReader(f)
        return reader.fieldnames, list(reader)


def test_three_methods_six_seeds_each_ordered_give_the_hand_computed_p(tmp_path):
    # every seed: dabi 4/4 > forward 2/4 > downsample 0/4 (plus a little seed-to-seed spread)
    dirs = []
    for seed in range(6):
        dirs.append(run(tmp_path, "dabi", seed, 4 if seed % 2 else 3))
        dirs.append(run(tmp_path, "forward", seed, 2))
        dirs.append(run(tmp_path, "downsample", seed, 0 if seed % 3 else 1))
    out = tmp_path / "out"
    assert main([str(d) for d in dirs] + ["--out", str(out)]) == 0
    for name in ("table2.md", "table2.csv", "table2.tex", "table2.png", "summary.csv",
                 "comparisons.csv", "seeds.png"):
        assert (out / name).is_file()

    cols, rows = read_csv(out / "summary.csv")
    assert tuple(cols) == SUMMARY_COLUMNS
    by = {r["method"]: r for r in rows}
    assert [r["method"] for r in rows] == ["downsample", "forward", "dabi"]  # table order
    assert by["dabi"]["seeds"] == "6" and by["dabi"]["trials"] == "24"
    assert float(by["dabi"]["total"]) == pytest.approx((3 * 75 + 3 * 100) / 6)
    assert float(by["forward"]["total"]) == 50
    assert float(by["downsample"]["total"]) == pytest.approx((2 * 25 + 4 * 0) / 6, abs=1e-4)  # 4 decimals
    for r in rows:
        assert float(r["ci_low"]) <= float(r["total"]) <= float(r["ci_high"])

    cols, rows = read_csv(out / "comparisons.csv")
    assert tuple(cols) == COMPARISON_COLUMNS
    assert [(r["method_a"], r["method_b"]) for r in rows] == [
        ("downsample", "forward"), ("downsample", "dabi"), ("forward", "dabi")]
    for r in rows:
        assert r["seeds"] == "6"
        assert float(r["p_value"]) == pytest.approx(2 / 64)  # all 6 seeds favour one side
        assert float(r["p_holm"]) == pytest.approx(0.09375)  # Holm over the 3 pairs
    assert float(rows[2]["diff"]) == pytest.approx(50 - 87.5)
    assert float(rows[2]["ci_low"]) <= float(rows[2]["diff"]) <= float(rows[2]["ci_high"]) < 0

    md = (out / "table2.md").read_text()
    assert "the training seed is the unit" in md
    assert "| dabi | Method 3 | 0: 75, 1: 100, 2: 75, 3: 100, 4: 75, 5: 100 | 87.5 |" in md
    assert "Pooled Wilson 95% CI, within-seed" in md and "95% Wilson CI" not in md
    assert "| forward | dabi | 6 | 0 : 6 | -37.5 |" in md and "| 0.0312 | 0.0938 |" in md
    # 3 pairs over 6 seeds: Holm's floor 3 x 2/64 = 0.094 is above 0.05, so nothing can resolve
    assert "no Holm-adjusted p below 0.0938: no pair can be called resolved" in md
    assert "that takes at least 7 seeds" in md


def test_seed_total_is_the_mean_over_seeds_not_the_pooled_rate(tmp_path):
    a = run(tmp_path, "dabi", 0, 1, trials=2)  # 50 %
    b = run(tmp_path, "dabi", 1, 0, trials=8)  # 0 %
    col = collect([a, b])
    ms = col.statistics.methods["dabi"]
    assert ms.total == 25 and col.summaries["dabi"].total_pct == 10  # pooled: 1 / 10
    assert [(c.seed, c.pct) for c in ms.counts] == [(0, 50), (1, 0)]


def test_missing_seeds_one_seed_and_no_common_seed(tmp_path):
    dirs = [run(tmp_path, "dabi", s, 4) for s in range(4)]
    dirs += [run(tmp_path, "forward", s, 1) for s in (0, 1, 2)]  # no seed 3
    dirs += [run(tmp_path, "downsample", 0, 2)]  # one seed
    dirs += [run(tmp_path, "my_aug", 9, 0)]  # no seed in common with anyone
    col = collect(dirs)
    st = col.statistics
    assert math.isnan(st.methods["downsample"].ci_low)  # one seed: no seed-aware interval
    pairs = {(c.method_a, c.method_b): c for c in st.comparisons}
    fd = pairs[("forward", "dabi")]
    assert fd.seeds == [0, 1, 2] and fd.diff == -75  # only the seeds both have
    assert fd.p_value == pytest.approx(2 / 8)
    assert (fd.a_higher, fd.b_higher) == (0, 3)  # dabi higher in every common seed
    one = pairs[("downsample", "dabi")]
    assert one.seeds == [0] and one.diff == -50 and one.p_value == 1.0 and math.isnan(one.ci_low)
    none = pairs[("dabi", "my_aug")]
    assert none.seeds == [] and math.isnan(none.diff) and math.isnan(none.p_value)
    assert math.isnan(none.p_holm)
    # the family for Holm is the 3 pairs with a p: downsample-forward, downsample-dabi, forward-dabi
    assert fd.p_holm == pytest.approx(min(1.0, 3 * 0.25))

    paths = write_tables(col, tmp_path / "out")
    _, srows = read_csv(paths["summary"])
    ds = next(r for r in srows if r["method"] == "downsample")
    assert (ds["seeds"], ds["total"], ds["ci_low"], ds["ci_high"]) == ("1", "50", "", "")
    _, crows = read_csv(paths["comparisons"])
    r = next(r for r in crows if r["method_b"] == "my_aug" and r["method_a"] == "dabi")
    assert r["seeds"] == "0" and r["diff"] == r["p_value"] == r["p_holm"] == ""
    md = format_markdown(col)
    assert "| dabi | my_aug | 0 | — | — | — | — | — |" in md
    assert "| forward | dabi | 3 | 0 : 3 | -75 |" in md
    # 3 pairs with a p, at most 3 seeds: 2/8 is the floor, 3 x 2/8 after Holm; 3 x 2/2^7 < 0.05
    assert ("3 pairs over at most 3 seeds, so no p can be below 0.25 and no Holm-adjusted p below "
            "0.75: no pair can be called resolved") in md
    assert "that takes at least 7 seeds (3 x 2/2^7 = 0.0469)" in md


def test_same_method_and_seed_twice_is_pooled_into_one_seed(tmp_path):
    a = run(tmp_path / "a", "dabi", 0, 4)
    b = run(tmp_path / "b", "dabi", 0, 0)
    col = collect([a, b])
    assert [(c.seed, c.successes, c.trials) for c in col.statistics.methods["dabi"].counts] == [
        (0, 4, 8)]
    assert any("pool their trials" in p for p in col.problems)


def test_reproducible_numbers_independent_of_other_methods(tmp_path):
    dirs = [run(tmp_path, "dabi", s, k) for s, k in enumerate([1, 3, 4, 2])]
    alone = collect(dirs).statistics.methods["dabi"]
    other = [run(tmp_path, "forward", s, 2) for s in range(4)]
    together = collect(dirs + other).statistics.methods["dabi"]
    assert (alone.ci_low, alone.ci_high) == (together.ci_low, together.ci_high)


def test_full_task_is_the_last_stage_of_the_results_task(tmp_path):
    def toy(seed, reached):  # a user task with stages [reach, hold]
        return {"method": "dabi", "seed": seed, "task": "reach", "stages": ["reach", "hold"],
                "objects": [{"object": "target", "trained": True, "trials": [
                    {"seed": k, "stages": {"reach": r >= 1, "hold": r >= 2}}
                    for k, r in enumerate(reached)]}]}
    dirs = [make_job(tmp_path, f"s{s}", [], toy(s, r)) for s, r in enumerate([[2, 1], [1, 1]])]
    ms = collect(dirs).statistics.methods["dabi"]
    assert [(c.seed, c.successes, c.trials) for c in ms.counts] == [(0, 1, 2), (1, 0, 2)]
    assert ms.total == 25


def one_sided_fisher(k, n, kf, nf):
    """P(a method's successes >= k | k + kf successes in n + nf trials): the hypergeometric tail."""
    total, both = k + kf, n + nf
    return sum(math.comb(n, x) * math.comb(nf, total - x)
               for x in range(k, min(n, total) + 1)) / math.comb(both, total)


def test_trained_methods_are_tested_against_the_floor_on_their_common_seeds(tmp_path):
    floor = {"baseline": "blind replay of the training demos"}
    dirs = [run(tmp_path, "downsample", 0, 7, trials=24), run(tmp_path, "dabi", 0, 6, trials=24),
            run(tmp_path, "downsample", 1, 20, trials=24),  # no replay at seed 1: left out
            run(tmp_path, "replay", 0, 2, trials=24, **floor)]
    out = tmp_path / "out"
    assert main([str(d) for d in dirs] + ["--out", str(out)]) == 0
    cols, rows = read_csv(out / "floor_tests.csv")
    assert tuple(cols) == FLOOR_TEST_COLUMNS
    by = {r["method"]: r for r in rows}
    assert set(by) == {"downsample", "dabi"} and {r["floor"] for r in rows} == {"replay"}
    assert (by["downsample"]["seeds"], by["downsample"]["successes"], by["downsample"]["trials"]) == ("1", "7", "24")
    p_down, p_dabi = one_sided_fisher(7, 24, 2, 24), one_sided_fisher(6, 24, 2, 24)
    assert float(by["downsample"]["p_value"]) == pytest.approx(p_down, rel=1e-5)
    assert float(by["dabi"]["p_value"]) == pytest.approx(p_dabi, rel=1e-5)
    # Holm over the 2 rows: the smaller p times 2, the larger times 1 (never below the first)
    assert float(by["downsample"]["p_holm"]) == pytest.approx(min(1, 2 * p_down), rel=1e-5)
    assert float(by["dabi"]["p_holm"]) == pytest.approx(min(1, max(2 * p_down, p_dabi)), rel=1e-5)
    assert float(by["dabi"]["diff"]) == pytest.approx(100 * (6 - 2) / 24, abs=1e-4)
    md = (out / "table2.md").read_text()
    assert "### Against the floor, trial by trial" in md and "| downsample | replay | 1 | 7/24 | 2/24 |" in md


def test_no_floor_no_floor_tests(tmp_path):
    dirs = [run(tmp_path, "downsample", 0, 7, trials=24), run(tmp_path, "replay", 0, 2, trials=24)]
    out = tmp_path / "out"
    assert main([str(d) for d in dirs] + ["--out", str(out)]) == 0
    assert not (out / "floor_tests.csv").exists()
    assert "Against the floor" not in (out / "table2.md").read_text()


def test_a_floor_at_several_seeds_counts_each_scene_once(tmp_path):
    # blind replay learns nothing: at seeds 0 and 1 it gives the same 24 trials (same trial
    # seeds, same outcomes), which are 24 scenes, not 48 independent draws
    floor = {"baseline": "blind replay of the training demos"}
    dirs = [run(tmp_path, "downsample", 0, 7, trials=24), run(tmp_path, "downsample", 1, 9, trials=24),
            run(tmp_path, "replay", 0, 2, trials=24, **floor), run(tmp_path, "replay", 1, 2, trials=24, **floor)]
    out = tmp_path / "out"
    assert main([str(d) for d in dirs] + ["--out", str(out)]) == 0
    _, rows = read_csv(out / "floor_tests.csv")
    (row,) = rows
    assert (row["seeds"], row["successes"], row["trials"]) == ("2", "16", "48")
    assert (row["floor_successes"], row["floor_trials"]) == ("2", "24")
    assert float(row["p_value"]) == pytest.approx(one_sided_fisher(16, 48, 2, 24), rel=1e-5)


def test_retabling_without_a_floor_removes_a_stale_floor_file(tmp_path):
    floor = {"baseline": "blind replay of the training demos"}
    out = tmp_path / "out"
    assert main([str(run(tmp_path, "downsample", 0, 7, trials=24)),
                 str(run(tmp_path, "replay", 0, 2, trials=24, **floor)), "--out", str(out)]) == 0
    assert (out / "floor_tests.csv").is_file()
    assert main([str(run(tmp_path / "b", "downsample", 0, 7, trials=24)), "--out", str(out)]) == 0
    assert not (out / "floor_tests.csv").exists()
