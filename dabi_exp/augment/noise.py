"""The noise control (``augment=noise``): is DABI just noise injection on the state?

R copies of downsample (every frame with the robot sample aligned to it), the state of every copy
but the first perturbed with Gaussian noise. Its per-dimension standard deviation is measured from
the training data as the spread of the follower state *within one camera period*: the root mean
square deviation of the samples of DABI's window (``-floor(N/2) .. ceil(N/2)`` around each frame)
from their window mean. So the noisy copies move the state about as far as DABI's time shifts do,
but at random and with the frame's own action targets, where DABI keeps state, actions and time
consistent.

Copy 0 stays clean, as DABI's copy at offset 0 is downsample itself. The noise of sample (episode,
copy, frame) is fixed by ``seed`` (like R fixed augmented copies, not fresh noise each draw):
reproducible and independent of DataLoader workers.

It needs nothing beyond the augmenter contract except the optional ``state_transform`` hook that
:class:`~dabi_exp.data.AugmentedDataset` calls once: plans are index arrays as for every method.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from dabi_exp.augment.base import AugmentConfigError
from dabi_exp.augment.index_window import IndexWindowAugmenter


class Noise(IndexWindowAugmenter):
    def __init__(self, ratio="auto", copies="auto", stride=1, extra="after", scale: float = 1.0,
                 seed: int = 0, off_slot="refuse"):
        super().__init__(ratio=ratio, copies=copies, stride=stride, extra=extra, off_slot=off_slot)
        if isinstance(scale, bool) or not isinstance(scale, (int, float)) or not scale >= 0:
            raise AugmentConfigError(f"augment.scale must be a number >= 0, got {scale!r}")
        self.scale = float(scale)
        self.seed = int(seed)

    def offsets(self, ratio: int) -> np.ndarray:
        return np.zeros(self.n_copies(ratio), dtype=np.int64)  # R copies of downsample's pairing

    def within_period_std(self, episodes: Sequence, frame_times: Sequence[np.ndarray]) -> np.ndarray:
        """Per-dimension RMS deviation of the follower state from its mean over DABI's window,
        pooled over every frame of every episode whose window lies inside the recording."""
        sq, count = 0.0, 0
        for ep, frame_t in zip(episodes, frame_times):
            ratio = int(self.resolve_ratio(ep.robot_t, frame_t))
            anchors = np.asarray(self.plans(ep.robot_t, frame_t)[0])
            window = anchors[:, None] + self.symmetric_offsets(self.n_copies(ratio))[None, :]
            inside = (anchors >= 0) & (window >= 0).all(1) & (window < len(ep.robot_t)).all(1)
            if not inside.any():
                continue
            states = np.asarray(ep.follower, dtype=np.float64)[window[inside]]  # [frames, C, 15]
            sq = sq + ((states - states.mean(1, keepdims=True)) ** 2).sum((0, 1))
            count += states.shape[0] * states.shape[1]
        if count == 0:
            raise AugmentConfigError("augment=noise: no camera period lies inside any episode, "
                                     "cannot measure the within-period spread of the state")
        return np.sqrt(sq / count).astype(np.float32)

    def state_transform(self, episodes, frame_times):
        std = self.scale * self.within_period_std(episodes, frame_times)
        self.measured_std = std
        seed = self.seed

        def perturb(state: np.ndarray, episode: int, copy: int, frame: int) -> np.ndarray:
            if copy == 0:
                return state
            rng = np.random.default_rng([seed, episode, copy, frame])
            return (state + std * rng.standard_normal(state.shape)).astype(state.dtype)

        return perturb

    def __repr__(self) -> str:
        return f"Noise(ratio={self.ratio or 'auto'}, copies={self.copies or 'auto'}, scale={self.scale})"
