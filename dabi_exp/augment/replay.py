"""``augment=replay``: not a way to train, the floor of Table II. The sweep's ``replay`` job trains
nothing; it replays the training demos' leader streams open loop (no images, no state) on the
same evaluation set as every method (``dabi_exp.evaluation.replay``). A policy that does not
beat it has not learned to use its cameras."""

from __future__ import annotations

from dabi_exp.augment.index_window import Downsample


class BlindReplay(Downsample):
    """Pairs like Method 1 (so the recordings are checked as for any method), but the pipeline
    evaluates blind replay instead of training (``trains_policy = False``)."""

    trains_policy = False
