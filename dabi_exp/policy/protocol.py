"""The training protocol of one run beyond the model: schedule, checkpoint rule, and its record.

``train_policy`` asks :class:`TrainingProtocol` for its callbacks and checks, and writes
``<run>/training.json`` when training ends: the budget (what an epoch is, planned and actual
optimizer steps), the schedule, and every checkpoint kept with its step. The pipeline reads that
record to pick the checkpoint(s) to evaluate and to stamp each ``results.json``.
"""

from __future__ import annotations

import json
import logging
from dataclasses import dataclass, field
from pathlib import Path

import torch
from lightning.pytorch.callbacks import ModelCheckpoint

from dabi_exp.util.atomic_io import atomic_write_text

from .budget import Budget
from .checkpoint_rule import Selected, parse_curve_steps, parse_rule, step_checkpoint_name, steps_to_keep
from .schedule import Schedule, ema_callbacks

log = logging.getLogger(__name__)
TRAINING_RECORD = "training.json"


@dataclass
class TrainingProtocol:
    schedule: Schedule = field(default_factory=Schedule)
    rule: str | int = "last"
    curve_steps: list[int] = field(default_factory=list)

    @classmethod
    def from_cfg(cls, cfg) -> TrainingProtocol:
        from omegaconf import DictConfig, OmegaConf

        sched = cfg.get("schedule")
        if isinstance(sched, DictConfig):
            sched = OmegaConf.to_container(sched, resolve=True)
        ev = cfg.get("eval") or {}
        return cls(schedule=Schedule.from_cfg(sched), rule=parse_rule(ev.get("checkpoint", "last")),
                   curve_steps=parse_curve_steps(ev.get("curve_steps")))

    @property
    def keep_steps(self) -> list[int]:
        return steps_to_keep(self.rule, self.curve_steps)

    def callbacks(self) -> list:
        return ema_callbacks(self.schedule)

    def check_against(self, budget: Budget, has_val: bool) -> None:
        if self.rule == "best_val" and not has_val:
            raise ValueError("eval.checkpoint=best_val needs a validation set, but there is none "
                             "(data.val_fraction is 0 or leaves no held-out unit)")
        planned = budget.planned_steps
        if isinstance(self.rule, int) and planned and planned > 0 and self.rule > planned:
            raise ValueError(f"eval.checkpoint={self.rule}: the budget stops at {planned} optimizer steps")
        late = [s for s in self.curve_steps if planned and planned > 0 and s > planned]
        if late:
            log.warning("eval.curve_steps %s lie beyond the budget's %d optimizer steps: not evaluated",
                        late, planned)

    def record(self, trainer, budget: Budget, callbacks: list, last: Path) -> dict:
        ckpt_dir = Path(last).parent
        steps = int(trainer.global_step)
        kept = {"last": {"path": str(last), "step": steps}}
        for cb in callbacks:
            if isinstance(cb, ModelCheckpoint) and cb.monitor and cb.best_model_path:
                best = Path(cb.best_model_path)
                kept["best_val"] = {"path": str(best), "step": _global_step(best),
                                    "val_loss": float(cb.best_model_score) if cb.best_model_score is not None else None}
        for s in self.keep_steps:
            path = ckpt_dir / step_checkpoint_name(s)
            if path.is_file():
                kept[f"step_{s}"] = {"path": str(path), "step": s}
        return {
            "budget": budget.as_dict(),
            "optimizer_steps": steps,
            # epochs this training began, from its steps: Lightning's current_epoch counts the epoch
            # a max_steps stop lands in when the run was never cut, but one less after a resume from
            # the checkpoint published at that last step, and a resumed job must record what an uncut one does
            "epochs_run": epochs_touched(steps, budget.steps_per_epoch, trainer.current_epoch),
            # the same steps in passes over this method's items (equal steps, unequal epochs)
            "epochs_equivalent": round(steps / budget.steps_per_epoch, 3) if budget.steps_per_epoch else None,
            "schedule": self.schedule.as_dict(),
            "checkpoint_rule": str(self.rule),
            "curve_steps": self.curve_steps,
            "checkpoints": kept,
        }

    def select(self, record: dict) -> tuple[Selected, list[Selected]]:
        """The primary checkpoint (by the rule) and the budget curve's, from a training record."""
        kept = record["checkpoints"]

        def pick(key: str, rule: str) -> Selected:
            if key not in kept:
                raise ValueError(f"eval.checkpoint={self.rule}: training kept no {key} checkpoint "
                                 f"(kept: {sorted(kept)})")
            c = kept[key]
            return Selected(rule, Path(c["path"]), int(c["step"]), c.get("val_loss"))

        primary = pick("last", "last") if self.rule == "last" else pick("best_val", "best_val") \
            if self.rule == "best_val" else pick(f"step_{self.rule}", "step")
        curve = []
        for s in self.curve_steps:
            key = "last" if s == kept["last"]["step"] and f"step_{s}" not in kept else f"step_{s}"
            if key in kept:
                curve.append(Selected("step", Path(kept[key]["path"]), s))
        return primary, curve


def epochs_touched(steps: int, steps_per_epoch: int | None, lightning_epoch: int) -> int:
    """Passes over the data a training of ``steps`` optimizer steps began (the last may be partial)."""
    if not steps_per_epoch:
        return int(lightning_epoch)  # no epoch length planned: only Lightning's count is known
    return -(-int(steps) // int(steps_per_epoch))


def _global_step(path: Path) -> int:
    ckpt = torch.load(path, map_location="cpu", weights_only=True, mmap=True)
    return int(ckpt["global_step"])


def write_training_record(run_dir: str | Path, record: dict) -> Path:
    return atomic_write_text(Path(run_dir) / TRAINING_RECORD, json.dumps(record, indent=2) + "\n")


def read_training_record(run_dir: str | Path) -> dict:
    path = Path(run_dir) / TRAINING_RECORD
    try:
        return json.loads(path.read_text(encoding="utf-8"))
    except (OSError, json.JSONDecodeError) as e:
        raise ValueError(f"{path}: cannot read the training record: {e}") from e
