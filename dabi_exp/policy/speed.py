"""Training speed options that are not Lightning Trainer arguments (keys of the ``trainer`` group).

Each one was measured on CPU (``benchmarks/train_step.py``); none is on by default because each
changes the numbers a seed produces (different rounding, so a different trained policy), although
not what is computed. The defaults reproduce earlier runs bit for bit at a fixed thread count.

- ``fused_optimizer``: AdamW's fused kernel (one pass over all parameters) instead of the
  per-tensor loop: the optimizer step is several times cheaper; rounding differs.
- ``channels_last``: the backbone's convolutions in NHWC memory format (oneDNN's native layout).
- ``compile``: ``torch.compile`` of the network (inductor; needs a C++ compiler; compiles for tens
  of seconds at the first steps, so it pays only on long runs).
"""

from __future__ import annotations

from typing import Any

import torch

SPEED_KEYS = ("fused_optimizer", "channels_last", "compile")


def pop_speed_options(trainer_kwargs: dict[str, Any]) -> dict[str, bool]:
    """Remove the speed keys from the Trainer arguments; each must be a boolean."""
    out = {}
    for key in SPEED_KEYS:
        value = trainer_kwargs.pop(key, False)
        if not isinstance(value, bool):
            raise ValueError(f"trainer.{key} must be true or false, got {value!r}")
        out[key] = value
    return out


def apply_speed_options(module, options: dict[str, bool]) -> None:
    """Set the options on a BiActLightningModule before fit (the checkpoint's keys are unchanged)."""
    if options.get("fused_optimizer"):
        module.optimizer_options = {"fused": True}
    if options.get("channels_last"):
        module.model.channels_last = True
        module.model.backbone.to(memory_format=torch.channels_last)
    if options.get("compile"):
        module.model.compile()  # in place: state_dict keys stay those of the eager model
