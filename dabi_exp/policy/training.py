"""``train_policy``: the one function the train app calls to fit Bi-ACT on a data module."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import lightning.pytorch as pl
import torch
from hydra.utils import get_class
from lightning.pytorch.callbacks import ModelCheckpoint, TQDMProgressBar
from omegaconf import DictConfig, OmegaConf

from .config import BiActConfig
from .lightning_module import BiActLightningModule
from .loggers import build_loggers
from .metrics_logger import MetricsCSVLogger

LAST_CKPT = "last.ckpt"
# Trainer arguments train_policy owns (set from run_dir / the callbacks below).
_RESERVED = ("callbacks", "logger", "default_root_dir", "enable_checkpointing")


def validate_trainer_cfg(trainer_cfg: DictConfig | dict) -> dict[str, Any]:
    tc = OmegaConf.to_container(trainer_cfg, resolve=True) if isinstance(trainer_cfg, DictConfig) else dict(trainer_cfg)
    for key in _RESERVED:
        if key in tc:
            raise ValueError(f"trainer.{key} is set by train_policy; remove it from the trainer config")
    max_steps = tc.get("max_steps", -1)
    if not isinstance(max_steps, int) or isinstance(max_steps, bool) or max_steps == 0 or max_steps < -1:
        raise ValueError(f"trainer.max_steps must be a positive integer (or -1 with max_epochs), got {max_steps!r}")
    if max_steps == -1 and tc.get("max_epochs") in (None, -1):
        raise ValueError("trainer.max_steps is -1 and trainer.max_epochs is unset: training would never stop")
    return tc


def _stats_of(datamodule) -> dict:
    stats = getattr(datamodule, "stats", None)
    if stats is None:
        datamodule.setup("fit")
        stats = datamodule.stats
    return stats


def _checkpoint_step(path: Path) -> int | None:
    try:
        ckpt = torch.load(path, map_location="cpu", weights_only=True, mmap=True)
        return int(ckpt.get("global_step"))
    except Exception:  # noqa: BLE001 - an unreadable last.ckpt fails loudly in fit() anyway
        return None


def train_policy(cfg: DictConfig, datamodule, run_dir: Path, resume: bool = False) -> Path:
    """Train Bi-ACT per ``cfg.model`` / ``cfg.trainer``; returns ``run_dir/checkpoints/last.ckpt``.

    Writes ``run_dir/metrics.csv`` (train/val loss, l1, kl) and ``run_dir/checkpoints/`` (``last.ckpt``
    plus ``best-*.ckpt`` by ``val/loss`` when the data module has a validation set). With ``resume``
    and an existing ``last.ckpt``, continues from it (same step count, optimiser, RNG-free loaders).
    """
    run_dir = Path(run_dir)
    model_cfg = BiActConfig.from_cfg(cfg.model)  # ValueError naming model.<key>
    trainer_kwargs = validate_trainer_cfg(cfg.trainer)
    seed = int(cfg.get("seed", 0))
    pl.seed_everything(seed, workers=True)

    stats = _stats_of(datamodule)
    camera_names = list(datamodule.camera_names)
    image_shape = tuple(datamodule.image_shape)
    module = BiActLightningModule(model_cfg.to_dict(), camera_names, image_shape, stats=stats)
    has_val = getattr(datamodule, "val_dataset", None) is not None and len(datamodule.val_dataset) > 0

    ckpt_dir = run_dir / "checkpoints"
    last = ckpt_dir / LAST_CKPT
    resume_from = last if (resume and last.is_file()) else None
    callbacks: list = []
    if has_val:
        callbacks.append(ModelCheckpoint(dirpath=ckpt_dir, filename="best-{step}", monitor="val/loss",
                                         mode="min", save_top_k=1, save_last=True, auto_insert_metric_name=False))
    else:
        trainer_kwargs["limit_val_batches"] = 0
        # No validation to hook on: refresh last.ckpt every val_check_interval steps instead, so a
        # killed job resumes from recent progress rather than the last (long) epoch end.
        every = trainer_kwargs.get("val_check_interval")
        every = every if isinstance(every, int) and not isinstance(every, bool) and every > 0 else None
        callbacks.append(ModelCheckpoint(dirpath=ckpt_dir, save_top_k=0, save_last=True,
                                         every_n_train_steps=every))
    if trainer_kwargs.get("enable_progress_bar", True):
        callbacks.append(TQDMProgressBar(refresh_rate=int(trainer_kwargs.pop("progress_refresh_rate", 1))))
    else:
        trainer_kwargs.pop("progress_refresh_rate", None)
    logger = MetricsCSVLogger(run_dir / "metrics.csv", append=resume_from is not None,
                              resume_step=_checkpoint_step(resume_from) if resume_from else None)
    logger = [logger, *build_loggers(cfg.get("logger"), run_dir)]  # metrics.csv first, then `logger:`
    trainer_cls = get_class(trainer_kwargs.pop("_target_", "lightning.pytorch.Trainer"))
    trainer = trainer_cls(**trainer_kwargs, callbacks=callbacks, logger=logger, default_root_dir=str(run_dir))
    trainer.fit(module, datamodule=datamodule, ckpt_path=str(resume_from) if resume_from else None)
    # ModelCheckpoint saves last.ckpt at validation / epoch ends; max_steps can stop between them.
    # Save the final state explicitly so last.ckpt is always the trained policy (all ranks call).
    trainer.save_checkpoint(str(last))
    return last
