"""One learning-rate schedule and weight averaging for every method (the ``schedule`` group).

- ``name: constant``: the optimizer's learning rates throughout (ACT's choice).
- ``name: warmup_cosine``: linear warm-up over ``warmup_steps`` from 0, then a cosine decay to
  ``min_lr_ratio`` x the base rate at the run's last planned optimizer step. The length comes from
  the budget (``trainer.max_steps`` or ``trainer.epochs`` x steps per epoch), so a method with more
  steps decays over its own run.
- ``ema_decay``: when set, an exponential moving average of the weights (Lightning's
  ``EMAWeightAveraging``) is what validation sees, what every checkpoint holds as its
  ``state_dict`` and what evaluation rolls out.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import asdict, dataclass

SCHEDULES = ("constant", "warmup_cosine")


@dataclass
class Schedule:
    name: str = "constant"
    warmup_steps: int = 0
    min_lr_ratio: float = 0.0
    ema_decay: float | None = None

    @classmethod
    def from_cfg(cls, cfg: Mapping | None) -> Schedule:
        cfg = dict(cfg or {})
        unknown = sorted(set(cfg) - {"name", "warmup_steps", "min_lr_ratio", "ema_decay"})
        if unknown:
            raise ValueError(f"unknown schedule config key(s): {', '.join('schedule.' + k for k in unknown)}")
        out = cls(**cfg)
        if out.name not in SCHEDULES:
            raise ValueError(f"schedule.name must be one of {list(SCHEDULES)}, got {out.name!r}")
        if not isinstance(out.warmup_steps, int) or isinstance(out.warmup_steps, bool) or out.warmup_steps < 0:
            raise ValueError(f"schedule.warmup_steps must be an integer >= 0, got {out.warmup_steps!r}")
        if not isinstance(out.min_lr_ratio, (int, float)) or not 0 <= out.min_lr_ratio <= 1:
            raise ValueError(f"schedule.min_lr_ratio must be in [0, 1], got {out.min_lr_ratio!r}")
        if out.ema_decay is not None and (not isinstance(out.ema_decay, (int, float))
                                          or not 0 < out.ema_decay < 1):
            raise ValueError(f"schedule.ema_decay must be null or in (0, 1), got {out.ema_decay!r}")
        return out

    def as_dict(self) -> dict:
        return asdict(self)

    def lr_factor(self, step: int, total_steps: int) -> float:
        """Multiplier of the base learning rates at optimizer step ``step`` (0-based)."""
        if self.name == "constant":
            return 1.0
        if step < self.warmup_steps:
            return (step + 1) / self.warmup_steps
        span = max(1, total_steps - self.warmup_steps)
        progress = min(1.0, (step - self.warmup_steps) / span)
        return self.min_lr_ratio + (1 - self.min_lr_ratio) * 0.5 * (1 + math.cos(math.pi * progress))


def attach_schedule(optimizer, schedule: Schedule | None, total_steps: int | None):
    """``configure_optimizers``' return value: the optimizer, with a per-step LambdaLR if scheduled."""
    import torch

    if schedule is None or schedule.name == "constant":
        return optimizer
    if not total_steps or total_steps < 1:
        raise ValueError("schedule.name=warmup_cosine needs a finite step budget "
                         "(trainer.max_steps, or trainer.budget=epochs with trainer.epochs)")
    scheduler = torch.optim.lr_scheduler.LambdaLR(
        optimizer, lambda step: schedule.lr_factor(step, total_steps))
    return {"optimizer": optimizer, "lr_scheduler": {"scheduler": scheduler, "interval": "step", "frequency": 1}}


def ema_callbacks(schedule: Schedule) -> list:
    if schedule.ema_decay is None:
        return []
    from lightning.pytorch.callbacks import EMAWeightAveraging

    return [EMAWeightAveraging(decay=float(schedule.ema_decay))]
