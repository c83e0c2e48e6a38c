"""Augmenters: how one camera frame is paired with robot samples in each augmented copy.

Add your own with one class (subclass :class:`Augmenter`, implement ``plans``) and one YAML file
``conf/augment/<name>.yaml`` holding ``_target_`` and its parameters.
"""

from dabi_exp.augment.base import AugmentConfigError, Augmenter, measured_ratio
from dabi_exp.augment.index_window import Dabi, Downsample, Forward, IndexWindowAugmenter, nearest_index
from dabi_exp.augment.nearest import Nearest
from dabi_exp.augment.noise import Noise

__all__ = [
    "AugmentConfigError", "Augmenter", "Dabi", "Downsample", "Forward", "IndexWindowAugmenter",
    "Nearest", "Noise", "measured_ratio", "nearest_index",
]
