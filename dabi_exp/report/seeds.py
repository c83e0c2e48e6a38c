"""Full-task success per training seed, and the two files that compare methods over seeds.

- ``summary.csv``: ``method, seeds, trials, total, ci_low, ci_high`` — total = mean over seeds
  of each seed's full-task success [%], 95 % interval from a two-level bootstrap (seeds, then the
  trials of each seed); ci empty with fewer than 2 seeds.
- ``comparisons.csv``: ``method_a, method_b, seeds, diff, ci_low, ci_high, p_value, p_holm`` —
  one row per pair of methods (table order, a before b); diff = mean over the seeds present for
  both of total_a - total_b [points], paired two-level bootstrap interval, p from the exact
  two-sided paired sign-flip test over those seeds (sampled beyond 20 seeds), p_holm Holm-adjusted
  over every pair in the file. Empty cells where a number is undefined (no common seed).

A seed's full-task success is its successes at the task's last stage (stages are cumulative;
Put-in-Drawer's is close) over all its trials (all objects pooled within the seed). Two results with the same method and seed are pooled into that one seed.
"""

from __future__ import annotations

import csv
import io
import math
from collections.abc import Iterable
from dataclasses import dataclass, field

from dabi_exp.report import statistics as st
from dabi_exp.formats.results import result_stages

SUMMARY_COLUMNS: tuple[str, ...] = ("method", "seeds", "trials", "total", "ci_low", "ci_high")
COMPARISON_COLUMNS: tuple[str, ...] = (
    "method_a", "method_b", "seeds", "diff", "ci_low", "ci_high", "p_value", "p_holm",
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
class SeedStatistics:
    methods: dict[str, MethodSeeds] = field(default_factory=dict)
    comparisons: list[Comparison] = field(default_factory=list)


def full_task_counts(results: dict) -> tuple[int, int]:
    """(full-task successes, trials) over every object of one results.json."""
    last = result_stages(results)[-1]  # stages are cumulative: the last one is the whole task
    k = n = 0
    for entry in results["objects"]:
        for trial in entry["trials"]:
            k += bool(trial["stages"][last])
            n += 1
    return k, n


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


def seed_statistics(results_by_method: dict[str, list[dict]], n_boot: int = st.N_BOOTSTRAP,
                    max_exact: int = st.MAX_EXACT_SEEDS,
                    n_resamples: int = st.N_PERMUTATIONS) -> SeedStatistics:
    """Summary per method and every pairwise comparison (in the dict's method order), Holm over
    all pairs."""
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
