"""The ``data`` config group parsed once, at start, into :class:`DataSettings`: the pipeline keeps
it in the run's plan and builds the data module from it, so ``data.*`` is read in one place and
a bad value fails before any recording or training, naming its key."""

from __future__ import annotations

from dataclasses import dataclass

from .sampling import check_sampling
from .split import check_split


@dataclass(frozen=True)
class DataSettings:
    chunk_size: int  # actions per training target (model.chunk_size by default)
    batch_size: int  # samples per optimiser step
    val_fraction: float  # units held out for validation; 0 trains on every demo
    split_seed: int
    num_workers: int
    sampling: str  # frames | episodes (data/sampling.py)
    split: str  # episodes | copies (data/split.py)

    @classmethod
    def from_cfg(cls, data_cfg) -> DataSettings:
        from dabi_exp.util.config_values import need_int

        try:
            val_fraction = float(data_cfg.val_fraction)
        except (TypeError, ValueError):
            raise ValueError(f"data.val_fraction must be a number in [0, 1), got {data_cfg.val_fraction!r}") from None
        if not 0 <= val_fraction < 1:
            raise ValueError(f"data.val_fraction must be in [0, 1), got {val_fraction}")
        return cls(chunk_size=int(need_int(data_cfg.chunk_size, "data.chunk_size", 1)),
                   batch_size=int(need_int(data_cfg.batch_size, "data.batch_size", 1)),
                   val_fraction=val_fraction,
                   split_seed=int(need_int(data_cfg.split_seed, "data.split_seed")),
                   num_workers=int(need_int(data_cfg.num_workers, "data.num_workers", 0)),
                   sampling=check_sampling(str(data_cfg.get("sampling", "frames"))),
                   split=check_split(str(data_cfg.get("split", "episodes"))))
