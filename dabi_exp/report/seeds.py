"""Full-task success per training seed, the two files that compare methods over seeds, and the
test of each trained method against a floor on its own trials.

- ``summary.csv``: ``method, seeds, trials, total, ci_low, ci_high`` — total = mean over seeds
  of each seed's full-task success [%], 95 % interval from a two-level bootstrap (seeds, then the
  trials of each seed); ci empty with fewer than 2 seeds.
- ``comparisons.csv``: ``method_a, method_b, seeds, diff, ci_low, ci_high, p_value, p_holm`` —
  one row per pair of methods (table order, a before b); diff = mean over the seeds present for
  both of total_a - total_b [points], paired two-level bootstrap interval, p from the exact
  two-sided paired sign-flip test over those seeds (sampled beyond 20 seeds), p_holm Holm-adjusted
  over every pair in the file. Empty cells where a number is undefined (no common seed).
- ``floor_tests.csv`` (when a method is a floor, such as blind replay, whose results.json names a
  ``baseline``): ``method, floor, seeds, successes, trials, floor_successes, floor_trials, diff,
  p_value, p_holm`` — each trained method against each floor: the method's trials at the seeds
  both have, pooled, against the floor's distinct scenes there (each object and trial seed once:
  blind replay gives the same trial at every seed); the one-sided Fisher exact test that the
  method's full-task rate exceeds the floor's, Holm-adjusted over the rows. It asks whether *these
  checkpoints* beat the floor on *these trials* (what a one-seed run such as ``table2_quick`` can
  resolve), not whether the method would at another seed: that is the paired comparison above.

A seed's full-task success is its successes at the task's last stage (stages are cumulative;
Put-in-Drawer's is close) over all its trials (all objects pooled within the seed). Two results with the same method and seed are pooled into that one seed.
"""

from __future__ import annotations

import csv
import io
import math
from collections.abc import Iterable, Iterator
from dataclasses import dataclass, field

from dabi_exp.report import statistics as st
from dabi_exp.formats.results import result_stages

SUMMARY_COLUMNS: tuple[str, ...] = ("method", "seeds", "trials", "total", "ci_low", "ci_high")
COMPARISON_COLUMNS: tuple[str, ...] = (
    "method_a", "method_b", "seeds", "diff", "ci_low", "ci_high", "p_value", "p_holm",
)
FLOOR_TEST_COLUMNS: tuple[str, ...] = (
    "method", "floor", "seeds", "successes", "trials", "floor_successes", "floor_trials", "diff",
    "p_value", "p_holm",
)


@dataclass(frozen=True)
class SeedCount:
    seed: int
    successes: int
    trials: int

    @property
    def pct(self) -> float:
        return 100.0 * self.successes / self.trials


@dataclass
class MethodSeeds:
    """One method's numbers with the seed as unit."""

    method: str
    counts: list[SeedCount]  # sorted by seed
    total: float  # mean over seeds of SeedCount.pct
    ci_low: float  # nan with < 2 seeds
    ci_high: float

    @property
    def seeds(self) -> list[int]:
        return [c.seed for c in self.counts]

    @property
    def trials(self) -> int:
        return sum(c.trials for c in self.counts)

    def count(self, seed: int) -> SeedCount | None:
        return next((c for c in self.counts if c.seed == seed), None)


@dataclass
class Comparison:
    method_a: str
    method_b: str
    seeds: list[int]  # present for both
    diff: float  # points, nan without a common seed
    ci_low: float
    ci_high: float
    p_value: float
    exact: bool  # all sign patterns enumerated (else sampled)
    p_holm: float = math.nan
    a_higher: int = 0  # seeds where a's full-task success beat b's
    b_higher: int = 0  # ... and the reverse (the rest are ties)


@dataclass
class FloorTest:
    """A trained method's pooled trials against a floor's (e.g. blind replay), seeds both have."""

    method: str
    floor: str
    seeds: list[int]
    successes: int
    trials: int
    floor_successes: int
    floor_trials: int
    p_value: float  # one-sided Fisher exact: the method's rate > the floor's; nan without trials
    p_holm: float = math.nan

    @property
    def diff(self) -> float:
        """Pooled full-task success of the method minus the floor's, in points."""
        if not self.trials or not self.floor_trials:
            return math.nan
        return 100.0 * (self.successes / self.trials - self.floor_successes / self.floor_trials)


@dataclass
class SeedStatistics:
    methods: dict[str, MethodSeeds] = field(default_factory=dict)
    comparisons: list[Comparison] = field(default_factory=list)
    floor_tests: list[FloorTest] = field(default_factory=list)


def full_task_outcomes(results: dict) -> Iterator[tuple[str, int, dict, bool]]:
    """(object, index, trial, full-task success) for every trial of every object of one
    results.json; stages are cumulative, so the last one is the whole task."""
    last = result_stages(results)[-1]
    for entry in results["objects"]:
        for i, trial in enumerate(entry["trials"]):
            yield entry["object"], i, trial, bool(trial["stages"][last])


def full_task_counts(results: dict) -> tuple[int, int]:
    """(full-task successes, trials) over every object of one results.json."""
    outcomes = [ok for *_, ok in full_task_outcomes(results)]
    return sum(outcomes), len(outcomes)


def seed_counts(results: Iterable[dict]) -> list[SeedCount]:
    """Per-seed counts of one method's results, sorted by seed (same seed pooled)."""
    pooled: dict[int, list[int]] = {}
    for data in results:
        k, n = full_task_counts(data)
        acc = pooled.setdefault(int(data["seed"]), [0, 0])
        acc[0] += k
        acc[1] += n
    return [SeedCount(s, k, n) for s, (k, n) in sorted(pooled.items())]


def method_seeds(method: str, counts: list[SeedCount], n_boot: int = st.N_BOOTSTRAP) -> MethodSeeds:
    lo, hi = st.two_level_bootstrap(
        [c.successes for c in counts], [c.trials for c in counts],
        rng=st.random_generator(f"summary:{method}"), n_boot=n_boot,
    )
    total = sum(c.pct for c in counts) / len(counts) if counts else math.nan
    return MethodSeeds(method=method, counts=counts, total=total, ci_low=lo, ci_high=hi)


def compare(a: MethodSeeds, b: MethodSeeds, n_boot: int = st.N_BOOTSTRAP,
            max_exact: int = st.MAX_EXACT_SEEDS, n_resamples: int = st.N_PERMUTATIONS) -> Comparison:
    """a vs b over the seeds present for both (p_holm left for :func:`seed_statistics`)."""
    common = sorted(set(a.seeds) & set(b.seeds))
    ca = [a.count(s) for s in common]
    cb = [b.count(s) for s in common]
    diffs = [x.pct - y.pct for x, y in zip(ca, cb)]
    key = f"{a.method}|{b.method}"
    p, exact = st.sign_flip_test(diffs, rng=st.random_generator(f"sign_flip:{key}"),
                                 max_exact=max_exact, n_resamples=n_resamples)
    if common:
        lo, hi = st.paired_two_level_bootstrap(
            [c.successes for c in ca], [c.trials for c in ca],
            [c.successes for c in cb], [c.trials for c in cb],
            rng=st.random_generator(f"comparison:{key}"), n_boot=n_boot,
        )
    else:
        lo = hi = math.nan
    return Comparison(method_a=a.method, method_b=b.method, seeds=common,
                      diff=sum(diffs) / len(diffs) if diffs else math.nan,
                      ci_low=lo, ci_high=hi, p_value=p, exact=exact,
                      a_higher=sum(d > 0 for d in diffs), b_higher=sum(d < 0 for d in diffs))


def scene_outcomes(results: Iterable[dict], seeds: Iterable[int]) -> tuple[int, int]:
    """(full-task successes, scenes) of the results at ``seeds``, each scene (object, trial seed)
    counted once, at the first seed that has it: a floor that learns nothing (blind replay
    replays the same demos whatever the training seed) gives the same trial at every seed, and
    counting it once per seed would make one trial look like many."""
    wanted = set(seeds)
    seen: dict[tuple, bool] = {}
    for data in sorted(results, key=lambda d: int(d["seed"])):
        if int(data["seed"]) in wanted:
            for obj, i, trial, ok in full_task_outcomes(data):
                seen.setdefault((obj, trial.get("seed", (int(data["seed"]), i))), ok)
    return sum(seen.values()), len(seen)


def floor_test(method: MethodSeeds, floor: str, floor_results: list[dict]) -> FloorTest:
    """``method``'s trials at the seeds it shares with the floor, pooled, against the floor's
    distinct scenes at those seeds (:func:`scene_outcomes`); p_holm left for :func:`seed_statistics`."""
    common = sorted(set(method.seeds) & {int(d["seed"]) for d in floor_results})
    k = sum(method.count(s).successes for s in common)
    n = sum(method.count(s).trials for s in common)
    kf, nf = scene_outcomes(floor_results, common)
    p = st.one_sided_fisher(k, n, kf, nf)
    return FloorTest(method=method.method, floor=floor, seeds=common, successes=k, trials=n,
                     floor_successes=kf, floor_trials=nf, p_value=p)


def seed_statistics(results_by_method: dict[str, list[dict]], n_boot: int = st.N_BOOTSTRAP,
                    max_exact: int = st.MAX_EXACT_SEEDS,
                    n_resamples: int = st.N_PERMUTATIONS,
                    floors: Iterable[str] = ()) -> SeedStatistics:
    """Summary per method and every pairwise comparison (in the dict's method order), Holm over
    all pairs; then every other method against each of ``floors`` (:func:`floor_test`), Holm over
    those tests."""
    out = SeedStatistics()
    for method, results in results_by_method.items():
        out.methods[method] = method_seeds(method, seed_counts(results), n_boot=n_boot)
    names = list(out.methods)
    for i, a in enumerate(names):
        for b in names[i + 1:]:
            out.comparisons.append(compare(out.methods[a], out.methods[b], n_boot=n_boot,
                                           max_exact=max_exact, n_resamples=n_resamples))
    for c, adjusted in zip(out.comparisons, st.holm([c.p_value for c in out.comparisons])):
        c.p_holm = adjusted
    floors = [f for f in floors if f in out.methods]
    for f in floors:
        for m in names:
            if m not in floors:
                out.floor_tests.append(floor_test(out.methods[m], f, list(results_by_method[f])))
    for t, adjusted in zip(out.floor_tests, st.holm([t.p_value for t in out.floor_tests])):
        t.p_holm = adjusted
    return out


# --------------------------------------------------------------------------- csv


def format_pct(x: float) -> str:
    return "" if math.isnan(x) else f"{round(x, 4):g}"


def format_p(x: float) -> str:
    return "" if math.isnan(x) else f"{x:.6g}"


def format_summary_csv(stats: SeedStatistics) -> str:
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(SUMMARY_COLUMNS)
    for m in stats.methods.values():
        w.writerow([m.method, len(m.counts), m.trials, format_pct(m.total), format_pct(m.ci_low),
                    format_pct(m.ci_high)])
    return buf.getvalue()


def format_comparisons_csv(stats: SeedStatistics) -> str:
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(COMPARISON_COLUMNS)
    for c in stats.comparisons:
        w.writerow([c.method_a, c.method_b, len(c.seeds), format_pct(c.diff), format_pct(c.ci_low),
                    format_pct(c.ci_high), format_p(c.p_value), format_p(c.p_holm)])
    return buf.getvalue()


def format_floor_tests_csv(stats: SeedStatistics) -> str:
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(FLOOR_TEST_COLUMNS)
    for t in stats.floor_tests:
        w.writerow([t.method, t.floor, len(t.seeds), t.successes, t.trials, t.floor_successes,
                    t.floor_trials, format_pct(t.diff), format_p(t.p_value), format_p(t.p_holm)])
    return buf.getvalue()
