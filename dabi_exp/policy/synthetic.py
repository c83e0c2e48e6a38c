"""Synthetic data in the AugmentedDataset item format, for tests and benchmarks of the policy
without recordings. The targets are a deterministic function of the inputs, so a model can fit them.
"""

from __future__ import annotations

import lightning.pytorch as pl
import numpy as np
import torch
from torch.utils.data import DataLoader, Dataset

from .normalizer import MIN_STD


class SyntheticChunkDataset(Dataset):
    """``n`` items: images uint8 [n_cams, 3, H, W], state float32[15], actions float32[k, 15],
    is_pad bool[k] (the last items' chunks run past an "episode end", as in real data)."""

    def __init__(self, n: int = 16, chunk_size: int = 5, image_shape=(32, 32), n_cams: int = 2,
                 seed: int = 0, pad_tail: bool = True) -> None:
        g = torch.Generator().manual_seed(seed)
        h, w = image_shape
        self.camera_names = [f"cam{i}" for i in range(n_cams)] if n_cams != 2 else ["overhead", "gripper"]
        self.image_shape = (h, w)
        self.images = torch.randint(0, 256, (n, n_cams, 3, h, w), dtype=torch.uint8, generator=g)
        phase = torch.linspace(0, 3.0, n)
        self.state = torch.stack([torch.sin(phase + 0.3 * j) * (1 + j) for j in range(15)], 1).float() + 5.0
        steps = torch.arange(1, chunk_size + 1).float() * 0.1
        self.actions = torch.stack(
            [torch.sin(phase[:, None] + steps[None] + 0.3 * j) * (1 + j) for j in range(15)], -1
        ).float() + 5.0
        self.is_pad = torch.zeros(n, chunk_size, dtype=torch.bool)
        if pad_tail:
            for i in range(max(0, n - chunk_size), n):  # chunk of item i runs past item n-1
                over = i + chunk_size - (n - 1)
                if over > 0:
                    self.is_pad[i, chunk_size - over:] = True
                    self.actions[i, chunk_size - over:] = 0.0

    def __len__(self) -> int:
        return len(self.state)

    def __getitem__(self, i: int) -> dict[str, torch.Tensor]:
        return {"images": self.images[i], "state": self.state[i], "actions": self.actions[i],
                "is_pad": self.is_pad[i]}

    def normalization_stats(self) -> dict[str, np.ndarray]:
        valid = ~self.is_pad.reshape(-1)
        acts = self.actions.reshape(-1, 15)[valid]
        return {
            "state_mean": self.state.mean(0).numpy(),
            "state_std": self.state.std(0).clamp_min(MIN_STD).numpy(),
            "action_mean": acts.mean(0).numpy(),
            "action_std": acts.std(0).clamp_min(MIN_STD).numpy(),
        }


class SyntheticDataModule(pl.LightningDataModule):
    """The DabiDataModule surface (train/val datasets, stats, camera_names, image_shape)."""

    def __init__(self, n_train: int = 16, n_val: int = 8, batch_size: int = 4, **dataset_kwargs) -> None:
        super().__init__()
        self.batch_size = batch_size
        self.train_dataset = SyntheticChunkDataset(n_train, seed=0, **dataset_kwargs)
        self.val_dataset = SyntheticChunkDataset(n_val, seed=1, **dataset_kwargs) if n_val else None
        self.stats = self.train_dataset.normalization_stats()
        self.camera_names = self.train_dataset.camera_names
        self.image_shape = self.train_dataset.image_shape

    def setup(self, stage=None) -> None:
        pass

    def train_dataloader(self):
        return DataLoader(self.train_dataset, batch_size=self.batch_size, shuffle=True)

    def val_dataloader(self):
        return [] if self.val_dataset is None else DataLoader(self.val_dataset, batch_size=self.batch_size)
