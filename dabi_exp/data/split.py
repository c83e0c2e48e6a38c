"""Train/validation split units (``data.split``): whole recorded episodes, or augmented copies.

``episodes`` (the default) holds out whole demonstrations: validation never sees a frame of a
training demo. ``copies`` is what ACT's code does when the augmented copies are fed to it as
episodes (the paper's likely protocol): the split is over (episode, copy), so for a many-copy method
validation copies are time-shifted near-copies of training ones, and a best-val checkpoint selects
on training data; for a one-copy method (downsample) it holds out whole demos, which training then
never sees (:func:`demo_coverage` counts them for the training record).
"""

from __future__ import annotations

import logging

import numpy as np

log = logging.getLogger(__name__)

SPLITS = ("episodes", "copies")


def check_split(split: str) -> str:
    if split not in SPLITS:
        raise ValueError(f"data.split must be one of {list(SPLITS)}, got {split!r}")
    return split


def split_units(n: int, val_fraction: float, seed: int) -> tuple[list[int], list[int]]:
    """Hold out ``round(n * val_fraction)`` of ``n`` units (at least 1 when asked, never all)."""
    if not 0 <= val_fraction < 1:
        raise ValueError(f"data.val_fraction must be in [0, 1), got {val_fraction}")
    if val_fraction == 0:
        return list(range(n)), []
    if n < 2:  # never silently: the user asked for a validation set
        log.warning("data.val_fraction=%g but there are %d episode(s) (or copies, with data.split=copies) "
                    "to split: too few to hold one out, so there is no validation set (best-* "
                    "checkpoints and val/loss are skipped)", val_fraction, n)
        return list(range(n)), []
    n_val = min(max(1, round(n * val_fraction)), n - 1)
    order = np.random.default_rng(seed).permutation(n)  # its own seed: the split never moves with `seed`
    return sorted(order[n_val:].tolist()), sorted(order[:n_val].tolist())


def split_copies(copies_per_episode: list[int], val_fraction: float,
                 seed: int) -> tuple[set[tuple[int, int]], set[tuple[int, int]]]:
    """(episode, copy) pairs for training and validation, split over all copies of all episodes."""
    units = [(e, c) for e, n in enumerate(copies_per_episode) for c in range(n)]
    train, val = split_units(len(units), val_fraction, seed)
    return {units[i] for i in train}, {units[i] for i in val}


def demo_coverage(n_demos: int, trained_demos) -> dict:
    """How many of the recorded demonstrations training saw at all, and how many it never saw
    (held out whole: every copy in validation). With ``copies`` a method with one copy per demo
    (downsample) has whole demos held out, a 10-copy method almost none: the two then differ in
    data, not only in what the selection saw; a table of them must say so."""
    trained = len(set(int(e) for e in trained_demos))
    return {"demos": int(n_demos), "demos_trained": trained, "demos_held_out": int(n_demos) - trained}
