"""Fixed sinusoidal position embeddings (DETR's 2-D sine for image tokens, 1-D for sequences)."""

from __future__ import annotations

import math

import torch


def sine_position_embedding_2d(
    height: int, width: int, dim: int, temperature: float = 10000.0, device=None, dtype=torch.float32
) -> torch.Tensor:
    """DETR's normalised 2-D sine embedding: [1, dim, height, width].

    The first ``dim/2`` channels encode y, the rest x; within each half, interleaved sin/cos
    at geometric frequencies. Coordinates are normalised to (0, 2*pi] so the embedding does not
    depend on the feature-map size in absolute terms.
    """
    if dim % 2:
        raise ValueError(f"position embedding dim must be even, got {dim}")
    half = dim // 2
    eps, scale = 1e-6, 2 * math.pi
    y = torch.arange(1, height + 1, device=device, dtype=torch.float32)
    x = torch.arange(1, width + 1, device=device, dtype=torch.float32)
    y = y / (y[-1] + eps) * scale
    x = x / (x[-1] + eps) * scale
    dim_t = torch.arange(half, device=device, dtype=torch.float32)
    dim_t = temperature ** (2 * torch.div(dim_t, 2, rounding_mode="floor") / half)
    pos_y = y[:, None] / dim_t  # [H, half]
    pos_x = x[:, None] / dim_t  # [W, half]
    pos_y = torch.stack((pos_y[:, 0::2].sin(), pos_y[:, 1::2].cos()), dim=2).flatten(1)
    pos_x = torch.stack((pos_x[:, 0::2].sin(), pos_x[:, 1::2].cos()), dim=2).flatten(1)
    pos = torch.cat(
        (pos_y[:, None, :].expand(height, width, half), pos_x[None, :, :].expand(height, width, half)), dim=2
    )
    return pos.permute(2, 0, 1).unsqueeze(0).to(dtype)


def sine_position_table_1d(length: int, dim: int) -> torch.Tensor:
    """The transformer paper's fixed sinusoid table: [length, dim]."""
    position = torch.arange(length, dtype=torch.float32)[:, None]
    div = torch.pow(10000.0, 2 * torch.div(torch.arange(dim), 2, rounding_mode="floor") / dim)
    table = position / div
    table[:, 0::2] = table[:, 0::2].sin()
    table[:, 1::2] = table[:, 1::2].cos()
    return table
