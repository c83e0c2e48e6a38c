"""Mean/std normaliser for state and actions, kept as buffers so it travels in the checkpoint."""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np
import torch
from torch import nn

MIN_STD = 1e-2  # a joint that never moves must not blow up the normalised values


class Normalizer(nn.Module):
    def __init__(self, state_dim: int = 15, action_dim: int = 15, oracle_dim: int = 0) -> None:
        """``oracle_dim`` > 0 adds ``oracle_mean``/``oracle_std`` (model.oracle_inputs); 0 keeps the
        state dict of a normaliser without them."""
        super().__init__()
        self.register_buffer("state_mean", torch.zeros(state_dim))
        self.register_buffer("state_std", torch.ones(state_dim))
        self.register_buffer("action_mean", torch.zeros(action_dim))
        self.register_buffer("action_std", torch.ones(action_dim))
        self.oracle_dim = int(oracle_dim)
        if self.oracle_dim:
            self.register_buffer("oracle_mean", torch.zeros(self.oracle_dim))
            self.register_buffer("oracle_std", torch.ones(self.oracle_dim))

    @classmethod
    def from_stats(cls, stats: Mapping[str, np.ndarray], state_dim: int = 15, action_dim: int = 15) -> Normalizer:
        norm = cls(state_dim, action_dim)
        norm.set_stats(stats)
        return norm

    def set_stats(self, stats: Mapping[str, np.ndarray]) -> None:
        keys = ("state_mean", "state_std", "action_mean", "action_std")
        if self.oracle_dim:
            keys += ("oracle_mean", "oracle_std")
        for key in keys:
            if key not in stats:
                raise ValueError(f"normalisation stats lack {key!r}")
            value = torch.as_tensor(np.asarray(stats[key], dtype=np.float32))
            buf = getattr(self, key)
            if value.shape != buf.shape:
                raise ValueError(f"normalisation stats {key!r} has shape {tuple(value.shape)}, "
                                 f"expected {tuple(buf.shape)}")
            if not torch.isfinite(value).all():
                raise ValueError(f"normalisation stats {key!r} holds NaN/inf")
            if key.endswith("_std") and not key.startswith("oracle"):  # the oracle's floor is the data's
                value = value.clamp_min(MIN_STD)
            buf.copy_(value)

    def normalize_state(self, state: torch.Tensor) -> torch.Tensor:
        return (state - self.state_mean) / self.state_std

    def normalize_action(self, action: torch.Tensor) -> torch.Tensor:
        return (action - self.action_mean) / self.action_std

    def normalize_oracle(self, oracle: torch.Tensor) -> torch.Tensor:
        return (oracle - self.oracle_mean) / self.oracle_std

    def unnormalize_action(self, action: torch.Tensor) -> torch.Tensor:
        return action * self.action_std + self.action_mean
