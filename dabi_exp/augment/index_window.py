"""Index-based methods of the paper: frame ``i`` is anchored at robot sample ``a0 + i*R``.

They assume synchronised streams at fixed intervals, as the paper does (§IV-C): after the first
frame, no timestamp is consulted, only sample counts. ``a0`` is the robot sample nearest the first
frame, so a camera that starts a few ticks after the robot is still aligned.
"""

from __future__ import annotations

import numpy as np

from dabi_exp.augment.base import Augmenter


def nearest_index(robot_t: np.ndarray, t: np.ndarray) -> np.ndarray:
    """Index of the robot sample nearest to each time in ``t`` (ties go to the earlier one)."""
    robot_t = np.asarray(robot_t, dtype=np.float64)
    t = np.asarray(t, dtype=np.float64)
    right = np.clip(np.searchsorted(robot_t, t), 1, len(robot_t) - 1)
    left = right - 1
    pick_right = (robot_t[right] - t) < (t - robot_t[left])
    return np.where(pick_right, right, left).astype(np.int64)


class IndexWindowAugmenter(Augmenter):
    """Copies at fixed sample offsets from each frame's anchor; subclasses choose the offsets."""

    def offsets(self, ratio: int) -> np.ndarray:
        raise NotImplementedError

    def plans(self, robot_t: np.ndarray, frame_t: np.ndarray) -> list[np.ndarray]:
        ratio = int(self.resolve_ratio(robot_t, frame_t))
        n_robot = len(robot_t)
        a0 = int(nearest_index(robot_t, np.asarray(frame_t[:1]))[0])
        anchors = a0 + ratio * np.arange(len(frame_t), dtype=np.int64)
        plans = []
        for j in self.window_offsets(self.offsets(ratio), ratio):
            idx = anchors + int(j)
            plans.append(np.where((idx >= 0) & (idx < n_robot), idx, -1).astype(np.int64))
        return plans


class Downsample(IndexWindowAugmenter):
    """Method 1: one copy, each frame with the robot sample aligned with it (offset 0)."""

    def __init__(self, ratio="auto", **_window):
        # copies/stride/extra do not apply: downsampling is a single copy at offset 0.
        super().__init__(ratio=ratio, copies=1)

    def offsets(self, ratio: int) -> np.ndarray:
        return np.zeros(1, dtype=np.int64)


class Forward(IndexWindowAugmenter):
    """Method 2: copies from this frame until the next one, offsets ``stride * (0 .. C-1)``."""

    def offsets(self, ratio: int) -> np.ndarray:
        return self.stride * np.arange(self.n_copies(ratio), dtype=np.int64)


class Dabi(IndexWindowAugmenter):
    """Method 3 (DABI): a window centred on the frame, ``-floor(N/2) .. ceil(N/2)`` for R = N+1."""

    def offsets(self, ratio: int) -> np.ndarray:
        return self.symmetric_offsets(self.n_copies(ratio))
