"""``train_policy``: the one function the train app calls to fit Bi-ACT on a data module."""

from __future__ import annotations

import copy
import logging
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import lightning.pytorch as pl
import torch
from lightning.fabric.utilities.exceptions import MisconfigurationException
from lightning.pytorch.utilities.exceptions import SIGTERMException
from lightning.pytorch.callbacks import ModelCheckpoint, TQDMProgressBar
from omegaconf import DictConfig, OmegaConf

from .checkpoints import AtomicCheckpointIO, ProvenanceCallback, clean_leftovers, pick_resume_checkpoint
from .exact_resume import CadenceCheckpoint, ResumableLoader, RngState
from .budget import Budget, apply_budget, plan_budget, pop_budget_keys
from .checkpoint_rule import SaveAtSteps
from .loggers import build_loggers
from .metrics_logger import MetricsCSVLogger
from .plugin import ModelSpec
from .speed import SPEED_KEYS, apply_speed_options, pop_speed_options
from .cost_record import TrainingCostCallback
from .protocol import TrainingProtocol, write_training_record

log = logging.getLogger(__name__)
LAST_CKPT = "last.ckpt"
# Trainer arguments train_policy owns (set from run_dir / the callbacks below).
_RESERVED = ("callbacks", "logger", "default_root_dir", "enable_checkpointing")


# Keys of the trainer group that train_policy consumes itself (never passed to the Trainer).
# checkpoint_every_n_steps: last.ckpt's cadence in optimizer steps (null = trainer.val_check_interval).
OWN_KEYS = ("_target_", "progress_refresh_rate", "checkpoint_every_n_steps", *SPEED_KEYS)
DEFAULT_TRAINER = "lightning.pytorch.Trainer"


def trainer_class(tc: dict) -> type:
    """The Trainer class ``trainer._target_`` names, checked before anything is built."""
    from dabi_exp.util.targets import resolve_target

    return resolve_target({"_target_": tc.get("_target_", DEFAULT_TRAINER)}, pl.Trainer, "trainer")


def _check_trainer_values(tc: dict, cls: type) -> None:
    """Unknown keys and values the Trainer would reject late (or with a ZeroDivisionError)."""
    import inspect

    from dabi_exp.util.config_values import need_int, need_number, unknown_keys

    params = inspect.signature(cls.__init__).parameters
    if not any(p.kind is p.VAR_KEYWORD for p in params.values()):
        msg = unknown_keys([k for k in tc if k not in OWN_KEYS], [p for p in params if p != "self"], "trainer")
        if msg:
            raise ValueError(msg)
    vci = tc.get("val_check_interval")
    if vci is not None:
        if isinstance(vci, float) and not vci.is_integer():
            need_number(vci, "trainer.val_check_interval", 0.0, 1.0, low_open=True)
        else:
            need_int(int(vci) if isinstance(vci, float) else vci, "trainer.val_check_interval", 1)
    for key, minimum in (("check_val_every_n_epoch", 1), ("max_epochs", -1), ("log_every_n_steps", 1),
                         ("accumulate_grad_batches", 1), ("num_sanity_val_steps", -1), ("min_steps", 0)):
        if tc.get(key) is not None:
            need_int(tc[key], f"trainer.{key}", minimum)
    for key in ("limit_train_batches", "limit_val_batches"):
        value = tc.get(key)
        if value is not None and not (isinstance(value, int) and not isinstance(value, bool) and value >= 0):
            need_number(value, f"trainer.{key}", 0.0, 1.0)
    need_number(tc.get("gradient_clip_val"), "trainer.gradient_clip_val", 0.0, allow_none=True)
    if tc.get("progress_refresh_rate") is not None:
        need_int(tc["progress_refresh_rate"], "trainer.progress_refresh_rate", 0)
    if tc.get("checkpoint_every_n_steps") is not None:
        need_int(tc["checkpoint_every_n_steps"], "trainer.checkpoint_every_n_steps", 1)


def validate_trainer_cfg(trainer_cfg: DictConfig | dict) -> dict[str, Any]:
    tc = OmegaConf.to_container(trainer_cfg, resolve=True) if isinstance(trainer_cfg, DictConfig) else dict(trainer_cfg)
    pop_speed_options(dict(tc))  # ValueError naming trainer.<key>
    for key in _RESERVED:
        if key in tc:
            raise ValueError(f"trainer.{key} is set by train_policy; remove it from the trainer config")
    # budget/epochs are ours, not Trainer arguments; with budget=epochs they set max_steps/max_epochs
    if pop_budget_keys(tc).budget == "steps":
        max_steps = tc.get("max_steps", -1)
        if not isinstance(max_steps, int) or isinstance(max_steps, bool) or max_steps == 0 or max_steps < -1:
            raise ValueError(f"trainer.max_steps must be a positive integer (or -1 with max_epochs), got {max_steps!r}")
        if max_steps == -1 and tc.get("max_epochs") in (None, -1):
            raise ValueError("trainer.max_steps is -1 and trainer.max_epochs is unset: training would never stop")
    _check_trainer_values(tc, trainer_class(tc))
    return tc


@dataclass(frozen=True)
class TrainingPlan:
    """What training takes of a job's config, parsed and checked once (the pipeline builds it at
    start, before any recording): the policy, the Trainer's arguments, the budget, the protocol
    (schedule, checkpoint rule, curve steps), the seed and the extra loggers."""

    model: ModelSpec
    trainer: dict[str, Any]  # checked Trainer arguments plus our own keys (OWN_KEYS); no budget keys
    budget: Budget
    protocol: TrainingProtocol
    seed: int = 0
    loggers: Any = None  # the `logger:` spec (build_loggers)

    @classmethod
    def from_cfg(cls, cfg: DictConfig, model: ModelSpec | None = None,
                 protocol: TrainingProtocol | None = None) -> TrainingPlan:
        """ValueError naming model.<key> / trainer.<key> / schedule.<key> / eval.checkpoint."""
        trainer = validate_trainer_cfg(cfg.trainer)
        raw = OmegaConf.to_container(cfg.trainer, resolve=True) if isinstance(cfg.trainer, DictConfig) \
            else dict(cfg.trainer)
        loggers = cfg.get("logger")
        return cls(model=model or ModelSpec.from_cfg(cfg.model), trainer=trainer, budget=pop_budget_keys(raw),
                   protocol=protocol or TrainingProtocol.from_cfg(cfg), seed=int(cfg.get("seed", 0)),
                   loggers=OmegaConf.to_container(loggers, resolve=True) if OmegaConf.is_config(loggers)
                   else loggers)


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


def checkpoint_cadence(trainer_kwargs: dict) -> int | None:
    """``trainer.checkpoint_every_n_steps`` (popped), else an integer ``val_check_interval``."""
    every = trainer_kwargs.pop("checkpoint_every_n_steps", None)
    if every is None:
        vci = trainer_kwargs.get("val_check_interval")
        every = vci if isinstance(vci, int) and not isinstance(vci, bool) and vci > 0 else None
    return every


def resumable_train_loader(datamodule, seed: int, world_size: int):
    """The data module's training loader as a :class:`ResumableLoader` (same batches; an order
    that is a function of ``(seed, epoch)``, restored mid-epoch on resume); the loader itself,
    with a warning, where that can't be done (several devices, a custom sampler)."""
    loader = datamodule.train_dataloader()
    exact = ResumableLoader.from_loader(loader, seed) if world_size == 1 else None
    if exact is None:
        log.warning("Training loader (%s, %d device(s)): a resumed job restarts the interrupted epoch's "
                    "data order; it is a valid run, not a bit-copy of an uninterrupted one",
                    type(loader.sampler).__name__, world_size)
        return loader
    return exact


def train_policy(plan: TrainingPlan, datamodule, run_dir: Path, resume: bool = False) -> Path:
    """Train the policy the plan names (``model._target_``, Bi-ACT by default) per its trainer
    settings; returns ``run_dir/checkpoints/last.ckpt``. ``plan``: a :class:`TrainingPlan`, the
    job's config parsed once (the pipeline parses it at start; elsewhere
    ``TrainingPlan.from_cfg(cfg)``).

    Writes ``run_dir/metrics.csv`` (train/val loss, l1, kl) and ``run_dir/checkpoints/`` (``last.ckpt``
    plus ``best-*.ckpt`` by ``val/loss`` when the data module has a validation set). With ``resume``
    and an existing ``last.ckpt``, continues from it bit-exactly (see exact_resume.py).
    """
    run_dir = Path(run_dir)
    if not isinstance(plan, TrainingPlan):
        raise TypeError(f"train_policy takes a TrainingPlan (TrainingPlan.from_cfg(cfg)), got {type(plan).__name__}")
    model, protocol, seed, budget = plan.model, plan.protocol, plan.seed, plan.budget
    trainer_kwargs = copy.deepcopy(plan.trainer)  # popped below; the plan stays as it was
    pl.seed_everything(seed, workers=True)

    stats = _stats_of(datamodule)
    camera_names = list(datamodule.camera_names)
    image_shape = tuple(datamodule.image_shape)
    speed = pop_speed_options(trainer_kwargs)
    module = model.build(camera_names, image_shape, stats)
    apply_speed_options(module, speed)
    has_val = getattr(datamodule, "val_dataset", None) is not None and len(datamodule.val_dataset) > 0

    ckpt_dir = run_dir / "checkpoints"
    last = ckpt_dir / LAST_CKPT
    clean_leftovers(ckpt_dir)
    # the newest intact checkpoint (last.ckpt unless a kill tore it), never a raw EOFError
    resume_from = pick_resume_checkpoint(ckpt_dir, LAST_CKPT) if resume else None
    every = checkpoint_cadence(trainer_kwargs)
    cost = TrainingCostCallback()  # training.json's cpu_seconds / wall_seconds, across resumes
    callbacks: list = [ProvenanceCallback(), cost]
    if has_val:
        # best by val/loss, and last.ckpt at every validation's end (after the best is updated)
        callbacks.append(ModelCheckpoint(dirpath=ckpt_dir, filename="best-{step}", monitor="val/loss",
                                         mode="min", save_top_k=1, save_last=True, auto_insert_metric_name=False,
                                         enable_version_counter=False))  # last.ckpt, never last-v1.ckpt
    else:
        trainer_kwargs["limit_val_batches"] = 0
    # last.ckpt every `every` steps where no validation writes it, so a killed job resumes from
    # recent progress rather than the last (long) epoch end
    callbacks.append(CadenceCheckpoint(last, every))
    rng_state = RngState()  # global RNG states in every checkpoint
    callbacks.append(rng_state)
    callbacks += protocol.callbacks()
    if protocol.keep_steps:
        callbacks.append(SaveAtSteps(ckpt_dir, protocol.keep_steps))
    if trainer_kwargs.get("enable_progress_bar", True):
        callbacks.append(TQDMProgressBar(refresh_rate=int(trainer_kwargs.pop("progress_refresh_rate", 1))))
    else:
        trainer_kwargs.pop("progress_refresh_rate", None)
    start_step = _checkpoint_step(resume_from) if resume_from else None
    logger = MetricsCSVLogger(run_dir / "metrics.csv", append=resume_from is not None, resume_step=start_step)
    logger = [logger, *build_loggers(plan.loggers, run_dir)]  # metrics.csv first, then `logger:`
    trainer_cls = trainer_class(trainer_kwargs)
    trainer_kwargs.pop("_target_", None)
    trainer_kwargs = apply_budget(budget, trainer_kwargs)
    # every checkpoint save is atomic in checkpoints/ itself (not via $TMPDIR)
    plugins = trainer_kwargs.pop("plugins", None) or []
    trainer_kwargs["plugins"] = [AtomicCheckpointIO(), *(plugins if isinstance(plugins, list) else [plugins])]
    try:
        trainer = trainer_cls(**trainer_kwargs, callbacks=callbacks, logger=logger, default_root_dir=str(run_dir))
    except (TypeError, ValueError, MisconfigurationException) as e:  # e.g. accelerator=gpu without one
        raise ValueError(f"trainer: {type(e).__name__}: {e}") from None
    # a policy's own work on the data before the first step (a frozen encoder's pretraining and
    # feature cache), inside the cost clock; a policy without the hook does nothing here
    prepare = getattr(module, "prepare_training_data", None)  # a plain LightningModule has none
    pretrain_record = prepare(datamodule, resume_from) if callable(prepare) else None
    loader = resumable_train_loader(datamodule, seed, trainer.world_size)
    # the loader's position in every checkpoint is the fit loop's
    rng_state.loader = loader if isinstance(loader, ResumableLoader) else None
    items = len(loader.sampler) if hasattr(loader.sampler, "__len__") else len(loader.dataset)
    budget = plan_budget(budget, items, sampling=str(getattr(datamodule, "sampling", "frames")),
                         batch_size=int(loader.batch_size), world_size=trainer.world_size)
    log.info("Budget: %s", budget.describe())
    protocol.check_against(budget, has_val)  # ValueError before any step: rule vs budget
    module.lr_schedule = (protocol.schedule, budget.planned_steps)
    # weights_only: a checkpoint is code under full unpickling; ours hold tensors + plain containers
    val = datamodule.val_dataloader() if has_val else None
    try:
        trainer.fit(module, train_dataloaders=loader, val_dataloaders=val,
                    ckpt_path=str(resume_from) if resume_from else None, weights_only=True)
    except SIGTERMException:  # Lightning's own SIGTERM path (a signal before our handler took over)
        from dabi_exp.util.preemption import Preempted

        raise Preempted(f"preempted by SIGTERM: the rerun resumes from {last}") from None
    # ModelCheckpoint saves last.ckpt at validation / epoch ends; max_steps can stop between them.
    # Save the final state explicitly so last.ckpt is always the trained policy (all ranks call).
    # A rerun of a job killed after training (e.g. during evaluation) trains nothing: its
    # last.ckpt is kept byte for byte, so the evaluation's journal (keyed by its SHA-256) still fits.
    if not (resume_from == last and trainer.global_step == start_step):
        trainer.save_checkpoint(str(last), weights_only=False)  # full state: resumable
    if trainer.is_global_zero:
        record = protocol.record(trainer, budget, callbacks, last)
        record.update(cost.record())
        if pretrain_record:
            record["pretrain"] = pretrain_record
        if getattr(datamodule, "coverage", None):  # which demos training saw (a user's datamodule may not say)
            record["demo_coverage"] = dict(datamodule.coverage)
        train_set = getattr(datamodule, "train_dataset", None)
        # window.off_slot=pair: how many frames went off their slot, 0 included (a clean stream's
        # explicit 0 is the timing study's control, not a missing number)
        pairs_off_slot = getattr(getattr(train_set, "augmenter", None), "off_slot", None) == "pair"
        if pairs_off_slot or getattr(train_set, "off_slot_frames", 0):
            record["off_slot_frames"] = {"frames": int(train_set.off_slot_frames),
                                         "of": int(train_set.reference_frames)}
        write_training_record(run_dir, record)
    return last
