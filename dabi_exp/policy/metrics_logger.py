"""A CSV logger that writes exactly one file (``<run dir>/metrics.csv``, a contract path).

Lightning's CSVLogger puts files under ``<save_dir>/<name>/<version>/`` and deletes an existing
``metrics.csv`` whenever its directory is not empty -- wrong for a run dir that also holds the
config and is resumed. This one writes to the given path, appends on resume (dropping rows at or
after the resumed step, which the crashed run logged but did not checkpoint), and widens the header
when new metric names appear.
"""

from __future__ import annotations

import csv
import io
from argparse import Namespace
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import torch
from lightning.pytorch.loggers.logger import Logger
from lightning.pytorch.utilities import rank_zero_only

from dabi_exp.util.atomic_io import atomic_write_text


class MetricsCSVLogger(Logger):
    def __init__(self, path: str | Path, append: bool = False, resume_step: int | None = None) -> None:
        super().__init__()
        self.path = Path(path)
        self._rows: list[dict[str, Any]] = []
        self._keys: list[str] = []
        self._pending = False
        if append and self.path.is_file():
            with self.path.open(newline="") as fh:
                reader = csv.DictReader(fh)
                self._keys = list(reader.fieldnames or [])
                for row in reader:
                    try:
                        step = int(float(row.get("step") or 0))
                    except ValueError:
                        step = 0
                    if resume_step is None or step < resume_step:
                        self._rows.append(row)
        elif self.path.is_file() and rank_zero_only.rank == 0:
            self.path.unlink()

    @property
    def name(self) -> str:
        return "metrics"

    @property
    def version(self) -> str:
        return ""

    @property
    def save_dir(self) -> str:
        return str(self.path.parent)

    @property
    def log_dir(self) -> str:
        return str(self.path.parent)

    @rank_zero_only
    def log_hyperparams(self, params: dict[str, Any] | Namespace, *args, **kwargs) -> None:
        pass  # the run's config_resolved.yaml and the checkpoint hold them

    @rank_zero_only
    def log_metrics(self, metrics: Mapping[str, float], step: int | None = None) -> None:
        row: dict[str, Any] = {k: (v.item() if isinstance(v, torch.Tensor) else v) for k, v in metrics.items()}
        row["step"] = step if step is not None else len(self._rows)
        for k in row:
            if k not in self._keys:
                self._keys.append(k)
        self._rows.append(row)
        self._pending = True

    @rank_zero_only
    def save(self) -> None:
        if not self._pending:
            return
        keys = ["step"] + sorted(k for k in self._keys if k != "step")
        text = io.StringIO(newline="")
        writer = csv.DictWriter(text, fieldnames=keys)
        writer.writeheader()
        writer.writerows(self._rows)
        # atomic and fsynced: a reader never sees half a file, and the rows are on disk before the
        # checkpoint that follows them is published (a full disk: DiskFullError, old file intact)
        atomic_write_text(self.path, text.getvalue())
        self._pending = False

    @rank_zero_only
    def finalize(self, status: str) -> None:
        self.save()
