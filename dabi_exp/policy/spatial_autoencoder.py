"""A frozen self-supervised visual encoder for Bi-ACT (``model.backbone.pretrain=spatial_autoencoder``).

A deep spatial autoencoder (Finn et al. 2016, "Deep Spatial Autoencoders for Visuomotor
Learning"): the policy's own backbone and a spatial softmax turn each frame into K feature points
(x, y), and a linear decoder per camera must redraw the frame, small and grey, from those 2K
numbers alone. Points that move with the scene's moving parts (the object, the arm, the drawer)
are what makes the redrawing possible, so the points learn to track them, from the frames alone:
no label a real recording lacks. The encoder is then frozen, and since a frozen encoder gives a
frame the same points every time, every training frame's points are computed once and cached
(:func:`frame_keypoints`); the dataset serves those instead of images, shared by every augmented
copy that pairs the frame, so a training step costs only the transformer.
"""

from __future__ import annotations

import logging
import time
from collections.abc import Mapping, Sequence

import numpy as np
import torch
from torch import nn

from .training_inputs import random_shift

log = logging.getLogger(__name__)

TARGET_HW = (12, 16)  # the redrawn frame (grey): small enough that 2K coordinates can carry it
CACHE_BATCH = 512     # frames per encoder call when caching


def grey_target(images: torch.Tensor) -> torch.Tensor:
    """uint8 [B, 3, H, W] -> the reconstruction target [B, 12*16]: grey in [0, 1], area-downsampled."""
    grey = images.float().div(255.0).mean(1, keepdim=True)
    return nn.functional.adaptive_avg_pool2d(grey, TARGET_HW).flatten(1)


class KeypointDecoders(nn.Module):
    """One linear decoder per camera: K (x, y) points -> that camera's grey frame at 12x16."""

    def __init__(self, n_cameras: int, keypoints: int) -> None:
        super().__init__()
        self.heads = nn.ModuleList(nn.Linear(2 * keypoints, TARGET_HW[0] * TARGET_HW[1])
                                   for _ in range(n_cameras))

    def forward(self, xy: torch.Tensor, camera: int) -> torch.Tensor:
        return self.heads[camera](xy.flatten(1))


def pretrain_spatial_autoencoder(model, frames: Mapping[str, Sequence[np.ndarray]], steps: int,
                                 batch: int, lr: float, shift: int) -> dict:
    """Train ``model``'s backbone and ``sae_keypoints`` (a :class:`~dabi_exp.policy.bi_act.BiActModel`
    built with the option) to redraw frames, then freeze them. ``frames``: per camera name, the
    episodes' uint8 [N, H, W, 3] frame arrays (memory-mapped is fine); each step draws ``batch``
    frames of every camera at random (torch's global generator, so the job's seed fixes them).
    Returns the record training.json keeps: steps, batch, first and last loss, CPU seconds."""
    names = list(frames)
    decoders = KeypointDecoders(len(names), model.cfg.keypoints)
    params = [*model.backbone.parameters(), *model.sae_keypoints.parameters(), *decoders.parameters()]
    opt = torch.optim.Adam(params, lr=lr)
    sizes = {n: np.array([len(f) for f in frames[n]]) for n in names}
    model.train()
    cpu0, losses = time.process_time(), []
    for step in range(int(steps)):
        loss = torch.zeros(())
        for c, name in enumerate(names):
            ep = torch.randint(0, len(sizes[name]), (batch,)).numpy()
            row = (torch.rand(batch).numpy() * sizes[name][ep]).astype(np.int64)
            imgs = torch.from_numpy(np.stack([frames[name][e][r] for e, r in zip(ep, row)])).permute(0, 3, 1, 2)
            target = grey_target(imgs)
            if shift > 0:  # the points must not hang on a pixel grid: the input shifts, the target not
                imgs = random_shift(imgs.unsqueeze(1), shift).squeeze(1)
            xy = model.keypoints_of(imgs)
            loss = loss + nn.functional.mse_loss(decoders(xy, c), target)
        opt.zero_grad(set_to_none=True)
        loss.backward()
        opt.step()
        losses.append(float(loss.detach()))
        if step % 500 == 0 or step == steps - 1:
            log.info("spatial autoencoder: step %d/%d, reconstruction MSE %.5f", step + 1, steps, losses[-1])
    for p in (*model.backbone.parameters(), *model.sae_keypoints.parameters()):
        p.requires_grad_(False)
    return {"method": "spatial_autoencoder", "steps": int(steps), "batch_per_camera": int(batch),
            "first_loss": losses[0], "last_loss": float(np.mean(losses[-50:])),
            "cpu_seconds": round(time.process_time() - cpu0, 3)}


@torch.no_grad()
def frame_keypoints(model, frames: np.ndarray) -> np.ndarray:
    """The frozen encoder's points of every frame: uint8 [N, H, W, 3] -> float32 [N, K, 2]."""
    out = np.empty((len(frames), model.cfg.keypoints, 2), dtype=np.float32)
    for start in range(0, len(frames), CACHE_BATCH):
        chunk = torch.from_numpy(np.array(frames[start:start + CACHE_BATCH])).permute(0, 3, 1, 2)  # a copy: memmaps are read-only
        out[start:start + len(chunk)] = model.keypoints_of(chunk).numpy()
    return out
