"""What training cost, in its own record: ``cpu_seconds`` and ``wall_seconds`` in training.json.

The clock's totals ride in every checkpoint (Lightning's callback state), so a job that was cut
and resumed reports the CPU of every attempt up to the checkpoint it resumed from, plus its own.
Work an attempt did after its last checkpoint is redone by the resume and counted once, there.
"""

from __future__ import annotations

from typing import Any

import lightning.pytorch as pl

from dabi_exp.util.cpu_clock import CostClock


class TrainingCostCallback(pl.Callback):
    """Keeps a :class:`CostClock` running from construction (just before ``fit``) and stores its
    totals in each checkpoint."""

    def __init__(self) -> None:
        self.clock = CostClock().start()

    def state_dict(self) -> dict[str, Any]:
        return {"cpu_seconds": self.clock.cpu_seconds(), "wall_seconds": self.clock.wall_seconds()}

    def load_state_dict(self, state_dict: dict[str, Any]) -> None:
        # the earlier attempts' totals (up to the checkpoint) become the prior; this attempt's clock
        # keeps running from its construction, so its own work before the checkpoint loaded (a
        # policy's prepare_training_data: a frozen encoder's feature cache) is counted too
        self.clock.prior_cpu_seconds = float(state_dict.get("cpu_seconds", 0.0))
        self.clock.prior_wall_seconds = float(state_dict.get("wall_seconds", 0.0))

    def record(self) -> dict:
        return self.clock.as_json()
