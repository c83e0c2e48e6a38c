"""How a training epoch draws items (``data.sampling``, the ``trainer.budget=epochs`` unit).

- ``frames``: every (episode, copy, frame) sample is one item of an epoch (a plain shuffled
  DataLoader over :class:`AugmentedDataset`).
- ``episodes``: ACT's ``EpisodicDataset``: one item per (episode, copy) -- the augmented copies are
  the "episodes" -- and each time an item is drawn it takes one random frame of that copy. An epoch
  is then ``ceil(items / batch)`` optimizer steps with the last partial batch kept, so 5 copies at
  batch 8 are 1 step per epoch and 50 copies are 7.

The episodic draw is a sampler (main process) yielding indices into the frame-level dataset, so a
batch is gathered exactly as with ``frames`` and the draw is a pure function of ``(seed, epoch)``:
reproducible, independent of DataLoader workers, and the same after a resume (Lightning calls
``set_epoch`` before every epoch).
"""

from __future__ import annotations

import math
from collections.abc import Iterator

import numpy as np
from torch.utils.data import Sampler

SAMPLINGS = ("frames", "episodes")


def check_sampling(sampling: str) -> str:
    if sampling not in SAMPLINGS:
        raise ValueError(f"data.sampling must be one of {list(SAMPLINGS)}, got {sampling!r}")
    return sampling


def copy_groups(index: np.ndarray) -> list[np.ndarray]:
    """Rows of ``index`` (``[n, 3]`` of episode, copy, frame) grouped by (episode, copy), in order."""
    if len(index) == 0:
        return []
    keys = index[:, 0] * (int(index[:, 1].max()) + 1) + index[:, 1]
    order = np.argsort(keys, kind="stable")
    cuts = np.flatnonzero(np.diff(keys[order])) + 1
    return np.split(order, cuts)


class EpisodicSampler(Sampler[int]):
    """One random frame of each (episode, copy) per epoch, in a random order of the copies."""

    def __init__(self, index: np.ndarray, seed: int, shuffle: bool = True):
        self.groups = copy_groups(np.asarray(index))
        if not self.groups:
            raise ValueError("data.sampling=episodes: the dataset has no samples")
        self.seed = int(seed)
        self.shuffle = shuffle
        self.epoch = 0

    def set_epoch(self, epoch: int) -> None:
        self.epoch = int(epoch)

    def __len__(self) -> int:
        return len(self.groups)

    def __iter__(self) -> Iterator[int]:
        rng = np.random.default_rng([self.seed, self.epoch])
        order = rng.permutation(len(self.groups)) if self.shuffle else np.arange(len(self.groups))
        picks = rng.integers(0, [len(g) for g in self.groups])  # one frame per copy, drawn each epoch
        for g in order:
            yield int(self.groups[g][picks[g]])


def items_per_epoch(n_samples: int, n_copy_groups: int, sampling: str) -> int:
    return n_copy_groups if check_sampling(sampling) == "episodes" else n_samples


def steps_per_epoch(items: int, batch_size: int, world_size: int = 1) -> int:
    """Optimizer steps of one epoch with the last partial batch kept (``drop_last=False``)."""
    return math.ceil(math.ceil(items / max(1, world_size)) / batch_size)
