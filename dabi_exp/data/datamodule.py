"""LightningDataModule over AugmentedDataset: train/val split by episode, normaliser from train."""

from __future__ import annotations

import logging
import multiprocessing
from collections.abc import Sequence

import lightning as L
import numpy as np
from torch.utils.data import DataLoader

from dabi_exp.augment import Augmenter
from dabi_exp.data.augmented_dataset import AugmentedDataset, BatchGatherDataset, collate_gathered
from dabi_exp.data.sampling import EpisodicSampler, check_sampling, items_per_epoch, steps_per_epoch
from dabi_exp.data.split import check_split, demo_coverage, split_copies, split_units
from dabi_exp.formats.recording import Episode

log = logging.getLogger(__name__)


def split_episodes(n: int, val_fraction: float, seed: int) -> tuple[list[int], list[int]]:
    """Hold out ``round(n * val_fraction)`` whole episodes (at least 1 when asked, never all)."""
    return split_units(n, val_fraction, seed)


def effective_workers(requested: int) -> int:
    """Daemonic processes (e.g. some launcher pools) may not fork children: load in-process there."""
    if requested > 0 and multiprocessing.current_process().daemon:
        log.warning("data.num_workers=%d ignored inside a daemonic worker process; using 0", requested)
        return 0
    return int(requested)


class DabiDataModule(L.LightningDataModule):
    def __init__(self, episodes: Sequence[Episode], augmenter: Augmenter, chunk_size: int,
                 batch_size: int, val_fraction: float = 0.2, split_seed: int = 1234,
                 num_workers: int = 0, sampling: str = "frames", split: str = "episodes",
                 seed: int = 0, label_keys: Sequence[str] = (), oracle_keys: Sequence[str] = (),
                 action_stride: int = 1):
        """``sampling``: ``frames`` | ``episodes`` (see data/sampling.py); ``split``: the
        validation unit, ``episodes`` | ``copies`` (data/split.py); ``seed``: episodic draws;
        ``label_keys``: per-episode meta.yaml labels the policy trains on (``labels`` in batches);
        ``oracle_keys``: per-episode meta.yaml values it is given as input (``oracle`` in batches,
        their ``oracle_mean``/``oracle_std`` in ``stats``); ``action_stride``: camera frames
        between a chunk's actions (``model.action_stride``)."""
        super().__init__()
        if int(batch_size) != batch_size or batch_size < 1:
            raise ValueError(f"data.batch_size must be an integer >= 1, got {batch_size}")
        if num_workers < 0:
            raise ValueError(f"data.num_workers must be >= 0, got {num_workers}")
        self.episodes = list(episodes)
        self.augmenter = augmenter
        self.chunk_size = int(chunk_size)
        self.batch_size = int(batch_size)
        self.num_workers = int(num_workers)
        self.sampling = check_sampling(sampling)
        self.split = check_split(split)
        self.seed = int(seed)
        self.label_keys = list(label_keys)
        self.action_stride = int(action_stride)
        self.oracle_keys = list(oracle_keys)
        self.val_fraction, self.split_seed = float(val_fraction), int(split_seed)
        self.train_idx, self.val_idx = split_episodes(len(self.episodes), val_fraction, split_seed) \
            if self.split == "episodes" else (list(range(len(self.episodes))), [])
        self.train_dataset: AugmentedDataset | None = None
        self.val_dataset: AugmentedDataset | None = None
        self.stats: dict[str, np.ndarray] | None = None
        self.coverage: dict | None = None  # demos trained / held out whole (data/split.py)

    def setup(self, stage: str | None = None) -> None:
        if self.train_dataset is not None:
            return
        if self.split == "copies":
            self._setup_copy_split()
            return
        self.train_dataset = AugmentedDataset([self.episodes[i] for i in self.train_idx],
                                              self.augmenter, self.chunk_size, label_keys=self.label_keys,
                                              oracle_keys=self.oracle_keys,
                                              action_stride=self.action_stride)
        self.coverage = demo_coverage(len(self.episodes), self.train_idx)
        if self.val_idx:
            self.val_dataset = AugmentedDataset([self.episodes[i] for i in self.val_idx],
                                                self.augmenter, self.chunk_size,
                                                camera_names=self.train_dataset.camera_names,
                                                label_keys=self.label_keys,
                                                label_stats=self.train_dataset.label_stats,
                                                oracle_keys=self.oracle_keys,
                                                oracle_stats=self.train_dataset.oracle_stats,
                                                action_stride=self.action_stride)
        self.stats = self._with_label_stats(self.train_dataset.normalization_stats())

    def _with_label_stats(self, stats: dict) -> dict:
        if self.train_dataset.label_stats is not None:
            stats = {**stats, **self.train_dataset.label_stats}
        if self.train_dataset.oracle_stats is not None:
            stats = {**stats, **self.train_dataset.oracle_stats}
        return stats

    def _setup_copy_split(self) -> None:
        every = AugmentedDataset(self.episodes, self.augmenter, self.chunk_size, action_stride=self.action_stride)
        train, val = split_copies(every.copies_per_episode, self.val_fraction, self.split_seed)
        self.train_dataset = AugmentedDataset(self.episodes, self.augmenter, self.chunk_size, keep_copies=train,
                                              label_keys=self.label_keys, oracle_keys=self.oracle_keys,
                                              action_stride=self.action_stride)
        self.coverage = demo_coverage(len(self.episodes), (e for e, _ in train))
        if val:
            self.val_dataset = AugmentedDataset(self.episodes, self.augmenter, self.chunk_size,
                                                camera_names=self.train_dataset.camera_names, keep_copies=val,
                                                label_keys=self.label_keys,
                                                label_stats=self.train_dataset.label_stats,
                                                oracle_keys=self.oracle_keys,
                                                oracle_stats=self.train_dataset.oracle_stats,
                                                action_stride=self.action_stride)
        self.stats = self._with_label_stats(self.train_dataset.normalization_stats())

    def epoch_items(self) -> int:
        """Items of one training epoch under ``sampling`` (frames, or (episode, copy) pairs)."""
        self.setup()
        return items_per_epoch(len(self.train_dataset), len(EpisodicSampler(self.train_dataset.index, 0)),
                               self.sampling)

    def steps_per_epoch(self, world_size: int = 1) -> int:
        return steps_per_epoch(self.epoch_items(), self.batch_size, world_size)

    @property
    def camera_names(self) -> list[str]:
        self.setup()
        return self.train_dataset.camera_names

    @property
    def image_shape(self) -> tuple[int, int]:
        self.setup()
        return self.train_dataset.image_shape

    def _loader(self, dataset: AugmentedDataset, shuffle: bool) -> DataLoader:
        workers = effective_workers(self.num_workers)
        # episodes: ACT's one random frame per (episode, copy); validation draws are fixed by the seed
        sampler = EpisodicSampler(dataset.index, self.seed if shuffle else self.seed + 1, shuffle) \
            if self.sampling == "episodes" else None
        # BatchGatherDataset: each batch of indices is gathered vectorised (same batches as per item)
        return DataLoader(BatchGatherDataset(dataset), batch_size=self.batch_size,
                          shuffle=shuffle and sampler is None, sampler=sampler, num_workers=workers,
                          persistent_workers=workers > 0, drop_last=False, collate_fn=collate_gathered)

    def train_dataloader(self) -> DataLoader:
        self.setup()
        return self._loader(self.train_dataset, shuffle=True)

    def val_dataloader(self):
        self.setup()
        return [] if self.val_dataset is None else self._loader(self.val_dataset, shuffle=False)
