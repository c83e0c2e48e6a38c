"""Training data: the augmented view over recordings and its LightningDataModule."""

from dabi_exp.data.augmented_dataset import MIN_STD, AugmentedDataset
from dabi_exp.data.datamodule import DabiDataModule, split_episodes

__all__ = ["MIN_STD", "AugmentedDataset", "DabiDataModule", "split_episodes"]
