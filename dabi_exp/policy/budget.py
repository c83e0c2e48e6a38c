"""The compute budget of one training run (``trainer.budget``, ``trainer.epochs``).

- ``steps``: stop at ``trainer.max_steps`` optimizer steps, whatever the method's dataset size
  (equal compute across methods).
- ``epochs``: stop after ``trainer.epochs`` passes over the method's own training set (ACT's
  protocol), so a method with 10 copies gets 10x the steps of one. What an epoch is depends on
  ``data.sampling`` (frames, or one item per (episode, copy)).

These two keys are ours, not Lightning Trainer arguments: :func:`pop_budget_keys` takes them out
of the trainer config and :func:`apply_budget` turns them into ``max_steps`` / ``max_epochs``.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

BUDGETS = ("steps", "epochs")


@dataclass
class Budget:
    budget: str  # steps | epochs
    epochs: int | None  # trainer.epochs (budget=epochs)
    max_steps: int  # trainer.max_steps as configured (budget=steps)
    sampling: str = "frames"
    epoch_items: int | None = None  # items of one epoch under data.sampling
    steps_per_epoch: int | None = None  # optimizer steps of one epoch (last partial batch kept)
    planned_steps: int | None = None  # optimizer steps the budget allows

    def as_dict(self) -> dict:
        return asdict(self)

    def describe(self) -> str:
        if self.budget == "epochs":
            return (f"trainer.budget=epochs: {self.epochs} epochs x {self.steps_per_epoch} steps "
                    f"({self.epoch_items} items per epoch, data.sampling={self.sampling}) = "
                    f"{self.planned_steps} optimizer steps")
        return (f"trainer.budget=steps: {self.planned_steps} optimizer steps "
                f"(an epoch is {self.steps_per_epoch} steps, {self.epoch_items} items, "
                f"data.sampling={self.sampling})")


def _positive_int(value, key: str) -> int:
    if not isinstance(value, int) or isinstance(value, bool) or value < 1:
        raise ValueError(f"{key} must be a positive integer, got {value!r}")
    return value


def pop_budget_keys(trainer_kwargs: dict) -> Budget:
    """Remove and check ``budget`` / ``epochs`` from a plain trainer dict (ValueError naming the key)."""
    budget = trainer_kwargs.pop("budget", "steps")
    epochs = trainer_kwargs.pop("epochs", None)
    if budget not in BUDGETS:
        raise ValueError(f"trainer.budget must be one of {list(BUDGETS)}, got {budget!r}")
    if budget == "epochs":
        _positive_int(epochs, "trainer.epochs (with trainer.budget=epochs)")
    elif epochs is not None:
        _positive_int(epochs, "trainer.epochs")
    return Budget(budget=budget, epochs=epochs, max_steps=int(trainer_kwargs.get("max_steps", -1)))


def plan_budget(budget: Budget, epoch_items: int, sampling: str, batch_size: int,
                world_size: int = 1) -> Budget:
    """Fill in what one epoch is for this method's data and the optimizer steps it allows."""
    from dabi_exp.data.sampling import steps_per_epoch

    budget.epoch_items, budget.sampling = int(epoch_items), str(sampling)
    budget.steps_per_epoch = steps_per_epoch(epoch_items, batch_size, world_size)
    budget.planned_steps = budget.epochs * budget.steps_per_epoch if budget.budget == "epochs" \
        else budget.max_steps
    return budget


def apply_budget(budget: Budget, trainer_kwargs: dict) -> dict:
    """Trainer ``max_steps``/``max_epochs`` that stop where the budget says."""
    if budget.budget == "epochs":
        trainer_kwargs["max_steps"] = -1
        trainer_kwargs["max_epochs"] = budget.epochs
    return trainer_kwargs
