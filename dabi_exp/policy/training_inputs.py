"""What a policy's inputs go through while it trains and never at inference: Gaussian noise on
the normalised follower state (``model.state_noise``) and a random shift of every image
(``model.image_shift``, DrQ's pad-and-crop). Each draws nothing when off, so a model without them
trains bit for bit as before they existed; the state is drawn before the images, as it always was."""

from __future__ import annotations

import torch


def perturb_training_inputs(images: torch.Tensor, state: torch.Tensor, state_noise: float,
                            image_shift: int) -> tuple[torch.Tensor, torch.Tensor]:
    """(images, state) with the training-time perturbations applied (state: normalised)."""
    if state_noise > 0:
        state = state + state_noise * torch.randn_like(state)
    if image_shift > 0:
        images = random_shift(images, image_shift)
    return images, state


def random_shift(images: torch.Tensor, pad: int) -> torch.Tensor:
    """uint8 [B, n, 3, H, W] -> the same, each image shifted by its own random (dx, dy) in
    [-pad, pad] pixels with its border pixels repeated (DrQ's pad-and-crop; Kostrikov et al. 2020)."""
    b, n, c, h, w = images.shape
    flat = images.reshape(b * n, c, h, w)
    padded = torch.nn.functional.pad(flat.float(), (pad, pad, pad, pad), mode="replicate").to(images.dtype)
    offsets = torch.randint(0, 2 * pad + 1, (b * n, 2)).tolist()
    out = torch.stack([padded[i, :, dy:dy + h, dx:dx + w] for i, (dy, dx) in enumerate(offsets)])
    return out.reshape(b, n, c, h, w)
