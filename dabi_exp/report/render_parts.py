"""What every format of Table II writes alike: numbers as text, the row order of a method's
objects and means, the caption, and the notes under the seed and comparison tables.

Markdown, LaTeX and the PNG figure (:mod:`.render_md`, :mod:`.render_tex`, :mod:`.render_png`) all
take their cells from here, so one number reads the same in every file.
"""

from __future__ import annotations

import math

from dabi_exp.report.aggregate import Collection
from dabi_exp.report.paper import PAPER_METHOD_SHORT, PAPER_TRIALS_PER_OBJECT
from dabi_exp.report.protocol_notes import selection_notes
from dabi_exp.report.seeds import Comparison, MethodSeeds
from dabi_exp.report.statistics import (
    MAX_EXACT_SEEDS,
    N_BOOTSTRAP,
    N_PERMUTATIONS,
    RESOLVED_BELOW,
    seeds_to_resolve,
    smallest_holm_p,
    smallest_sign_flip_p,
)

GROUP_TITLES = {"trained": "Trained", "untrained": "Untrained", "all": "All"}
DASH = "—"


def stage_title(column: str) -> str:
    return column.replace("_", " ").capitalize()


def table_columns(col: Collection) -> tuple[str, ...]:
    """Table columns: the task's stages, then total (= the last stage, as stages are cumulative)."""
    return (*col.stages, "total")


def pct_text(x: float) -> str:
    """Percent for humans: integers without decimals, otherwise one decimal."""
    return f"{x:.0f}" if abs(x - round(x)) < 0.05 else f"{x:.1f}"


def ours_text(mean: dict, std: dict, col: str, pm: str) -> str:
    s = next(reversed(mean)) if col == "total" else col  # total = the last (cumulative) stage
    text = pct_text(mean[s])
    if std[s] is not None:
        text += f"{pm}{pct_text(std[s])}"
    return text


def paper_text(paper: dict | None, col: str) -> str:
    return DASH if paper is None else pct_text(paper[col])


def method_title(method: str, col: Collection) -> str:
    short = PAPER_METHOD_SHORT.get(method) if col.paper_table is not None else None
    return f"{method} ({short})" if short else method


def caption_lines(col: Collection) -> list[str]:
    return [
        (
            "Cells: ours (paper). Ours = mean ± std across seeds (one run per seed; plain value with "
        "one seed); paper = the paper's Table II (real robot, "
        f"{PAPER_TRIALS_PER_OBJECT} trials per object); {DASH} = no paper numbers for that method. "
        f"Stages are cumulative, so Total = {stage_title(col.stages[-1])} = full-task success. Mean rows average over the "
        "objects evaluated (the paper's mean over the same objects). table2.csv holds the values "
        "pooled over all trials of all seeds."
        ),
    ] + selection_notes(col.runs)  # e.g. best-val on near-copies of the training data


def ci_text(lo: float, hi: float, sep: str = "–") -> str:
    return DASH if math.isnan(lo) else f"{pct_text(lo)}{sep}{pct_text(hi)}"


def per_seed_text(ms: MethodSeeds) -> str:
    return ", ".join(f"{c.seed}: {pct_text(c.pct)}" for c in ms.counts)


def p_text(p: float) -> str:
    return DASH if math.isnan(p) else f"{p:.3g}"


def wins_text(c: Comparison) -> str:
    return f"{c.a_higher} : {c.b_higher}" if c.seeds else DASH


def object_rows(col: Collection, method: str):
    """Table order of one method's object rows: (first row of the method, group, first of group, cell)."""
    first_row = True
    for group in ("trained", "untrained"):
        for i, obj in enumerate(col.objects(method, group)):
            yield first_row, group, i == 0, col.cells[(method, obj)]
            first_row = False


def mean_rows(col: Collection, method: str):
    """One method's mean rows: (first mean row, group, group aggregate) for trained/untrained/all."""
    groups = [g for g in ("trained", "untrained", "all") if (method, g) in col.groups]
    for i, group in enumerate(groups):
        yield i == 0, group, col.groups[(method, group)]


SEED_SUMMARY_NOTE = (
    "The training seed is the unit: Total = mean over seeds of each seed's full-task success; "
    "95% CI over seeds = two-level bootstrap (seeds, then trials within each seed; "
    f"{N_BOOTSTRAP} resamples, seeded), {DASH} with one seed. With few seeds (under about 5) the "
    "bootstrap interval is too narrow: read it with the per-seed totals. The pooled Wilson "
    "interval treats every trial of every seed as independent, so it is a within-seed figure "
    "that ignores the seed-to-seed spread. Steps = optimizer steps behind the evaluated weights (results.json steps). "
    "Numbers as in summary.csv."
)
COMPARISONS_NOTE = (
    "Diff = mean over the seeds both methods have of (A - B) full-task success, in points; 95% "
    "CI from the paired two-level bootstrap; p = two-sided paired sign-flip permutation test over "
    f"seeds (all 2^n sign patterns up to {MAX_EXACT_SEEDS} seeds, {N_PERMUTATIONS} sampled "
    "beyond), so with n seeds no p can be below 2/2^n (0.5 with 2 seeds, 0.03125 with 6); "
    "p (Holm) = Holm-adjusted over every pair listed. A > B : A < B = the seeds where A's "
    "full-task success was higher : lower (the rest tied). Numbers as in comparisons.csv."
)


FLOOR_TESTS_NOTE = (
    "Each trained method against the floor on the same scenes: the method's trials at the seeds "
    "both have, pooled, against the floor's distinct scenes there (each counted once: blind replay "
    "gives the same trial at every seed); p = one-sided Fisher exact test that the method's "
    "full-task rate exceeds the floor's, p (Holm) = Holm-adjusted over the rows; the floor is "
    "beaten on these trials at p (Holm) < 0.05. It speaks for these checkpoints on these trials, not for another training "
    "seed (that is the paired comparison over seeds). Numbers as in floor_tests.csv."
)


def resolution_note(comparisons: list[Comparison]) -> str:
    """What the table's size allows before any number is read: the smallest p and Holm-adjusted
    p this many seeds and pairs can give, and whether any pair can be called resolved at all
    (Holm multiplies the smallest p by the number of pairs, so few seeds and many pairs can make
    that impossible whatever the runs show)."""
    tested = [c for c in comparisons if not math.isnan(c.p_value)]
    if not tested:
        return ""
    n_pairs, n_seeds = len(tested), max(len(c.seeds) for c in tested)
    p_min, holm_min = smallest_sign_flip_p(n_seeds), smallest_holm_p(n_seeds, n_pairs)
    pairs, seeds = ("pair" if n_pairs == 1 else "pairs"), ("seed" if n_seeds == 1 else "seeds")
    text = (f"This table's size: {n_pairs} {pairs} over at most {n_seeds} {seeds}, so no p can be "
            f"below {p_text(p_min)} and no Holm-adjusted p below {p_text(holm_min)}")
    if holm_min < RESOLVED_BELOW:
        return text + f"; a pair is called resolved at p (Holm) < {RESOLVED_BELOW:g}."
    need = seeds_to_resolve(n_pairs)
    text += (f": no pair can be called resolved (p (Holm) < {RESOLVED_BELOW:g}) whatever the runs "
             "show; ")
    if need is None:
        return text + f"that takes more than {MAX_EXACT_SEEDS} seeds."
    return text + (f"that takes at least {need} seeds ({n_pairs} x 2/2^{need} = "
                   f"{p_text(smallest_holm_p(need, n_pairs))}).")
