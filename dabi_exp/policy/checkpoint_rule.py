"""Which checkpoint(s) a run is judged by (``eval.checkpoint``, ``eval.curve_steps``).

The rule is fixed in the config before training and recorded in every ``results.json``:

- ``last``: the weights at the end of the budget (the primary endpoint of a fixed protocol);
- ``best_val``: the lowest ``val/loss`` seen (ACT's rule; needs a validation set, and with
  ``data.split=copies`` that set is near-copies of the training data: say so in any table);
- an integer ``N``: the weights after exactly ``N`` optimizer steps.

``eval.curve_steps`` lists more step counts to keep and evaluate from the same run (a budget
curve for the cost of one training run): each is saved as ``checkpoints/step_<N>.ckpt`` when the
run reaches it.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path

import lightning.pytorch as pl

NAMED_RULES = ("last", "best_val")


def _is_step(value) -> bool:
    return isinstance(value, int) and not isinstance(value, bool) and value >= 1


def parse_rule(value) -> str | int:
    if value in NAMED_RULES:
        return value
    if _is_step(value):
        return int(value)
    if isinstance(value, str) and value.isdigit() and int(value) >= 1:
        return int(value)
    raise ValueError(f"eval.checkpoint must be one of {list(NAMED_RULES)} or a positive step count, "
                     f"got {value!r}")


def parse_curve_steps(values: Iterable | None) -> list[int]:
    steps = list(values or [])
    bad = [v for v in steps if not _is_step(v)]
    if bad:
        raise ValueError(f"eval.curve_steps must be a list of positive step counts, got {bad!r}")
    return sorted(set(int(v) for v in steps))


def steps_to_keep(rule: str | int, curve_steps: list[int]) -> list[int]:
    """Step counts whose checkpoint training must save."""
    return sorted(set(curve_steps) | ({rule} if isinstance(rule, int) else set()))


def step_checkpoint_name(step: int) -> str:
    return f"step_{int(step)}.ckpt"


class SaveAtSteps(pl.Callback):
    """Save ``<dir>/step_<N>.ckpt`` right after optimizer step ``N`` for each requested ``N``."""

    def __init__(self, dirpath: str | Path, steps: Iterable[int]):
        self.dirpath = Path(dirpath)
        self.steps = set(int(s) for s in steps)

    def on_train_batch_end(self, trainer, pl_module, outputs, batch, batch_idx):
        step = trainer.global_step
        if step in self.steps:
            path = self.dirpath / step_checkpoint_name(step)
            if not path.is_file():  # a resumed run keeps the one it already saved
                trainer.save_checkpoint(str(path))


@dataclass
class Selected:
    """One checkpoint to evaluate: where it is, its optimizer step, and why it was chosen."""

    rule: str  # "last" | "best_val" | "step" (the rule that picked it)
    path: Path
    step: int
    val_loss: float | None = None

    def as_dict(self) -> dict:
        return {"rule": self.rule, "path": str(self.path), "step": self.step,
                **({"val_loss": self.val_loss} if self.val_loss is not None else {})}
