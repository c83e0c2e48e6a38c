"""The study's pipeline as plain functions: record (cached) -> train -> evaluate -> this run's table.

``dabi_exp.train`` is a thin Hydra entry point around :func:`run_pipeline`; tests call the same
functions with composed configs.
"""

from __future__ import annotations

import dataclasses
import logging
from dataclasses import dataclass
from pathlib import Path

import torch
from omegaconf import DictConfig, OmegaConf

from dabi_exp.augment import Augmenter
from dabi_exp.data import DabiDataModule
from dabi_exp.data.settings import DataSettings
from dabi_exp.evaluation.checkpoints import EvaluationPlan, evaluate_run
from dabi_exp.evaluation.evaluator import with_demo_recordings
from dabi_exp.evaluation.placements import check_oracle_supply
from dabi_exp.evaluation.replay import replay_checked
from dabi_exp.formats.recording import RecordingError, load_dataset
from dabi_exp.formats.results import RESULTS_RELPATH, load_results
from dabi_exp.policy.loggers import check_logger_spec
from dabi_exp.policy.plugin import ModelSpec
from dabi_exp.policy.protocol import TrainingProtocol, read_training_record
from dabi_exp.policy.training import TrainingPlan, train_policy
from dabi_exp.report import run_table
from dabi_exp.run.run_state import RESUME, SKIP, plan_run, resume_mode
from dabi_exp.source import prepare_recordings, source_kind
from dabi_exp.source.parallel_record import resolve_workers
from dabi_exp.tasks.seam import Task, check_env_source
from dabi_exp.util.atomic_io import atomic_write_text
from dabi_exp.util.config_values import check_seed, check_threads
from dabi_exp.util.targets import instantiate_checked
from dabi_exp.util.threads import job_threads, launcher_jobs

log = logging.getLogger(__name__)


def build_augmenter(augment_cfg: DictConfig) -> Augmenter:
    """Build ``augment`` (window parameters already interpolated) once its class is known to be
    an :class:`Augmenter`: a config is code, so nothing else named by ``_target_`` is ever called."""
    return instantiate_checked(augment_cfg, Augmenter, "augment")


def check_sim_window(augmenter: Augmenter, source_cfg: DictConfig) -> None:
    """The sim's rates are known up front: check any augmenter's window against them (the
    augmenter contract: :meth:`Augmenter.check_ratio`, the built-in methods' and a user's alike)."""
    augmenter.check_ratio(float(source_cfg.robot_hz) / float(source_cfg.camera_hz))


@dataclass(frozen=True)
class RunPlan:
    """One job's config parsed into objects, once, at start: each stage then takes its part of
    the plan, not the whole config."""

    augmenter: Augmenter
    task: Task
    data: DataSettings  # the data.* keys
    training: TrainingPlan  # the policy, Trainer settings, budget, protocol, seed, loggers
    evaluation: EvaluationPlan  # the task env's source, eval settings, method, seed, protocol

    @property
    def model(self) -> ModelSpec:  # the policy class (model._target_) and its typed config
        return self.training.model


def check_config(cfg: DictConfig) -> Augmenter:
    """Everything that can be checked before any recording or training starts."""
    return parse_run(cfg).augmenter


def parse_run(cfg: DictConfig) -> RunPlan:
    """Check everything that can be checked before any recording or training starts, and keep
    what was parsed (each part then gets only what it needs)."""
    check_seed(cfg.get("seed", 0))
    check_threads(cfg.get("threads", "auto"))
    resolve_workers(cfg.get("record_workers", "auto"), 1)  # a bad value fails before any work
    resume_mode(cfg.get("resume", "auto"))
    kind = source_kind(cfg.source)
    task = Task.from_cfg(cfg.task)
    augmenter = build_augmenter(cfg.augment)
    if kind == "sim" and cfg.augment.get("ratio", "auto") == "auto":
        check_sim_window(augmenter, cfg.source)
    model = ModelSpec.from_cfg(cfg.model)  # model._target_ checked, then ValueError naming model.<key>
    protocol = TrainingProtocol.from_cfg(cfg)  # schedule.*, eval.checkpoint/curve_steps
    training = TrainingPlan.from_cfg(cfg, model=model, protocol=protocol)  # ValueError naming trainer.<key>
    data = DataSettings.from_cfg(cfg.data)  # ValueError naming data.<key>
    check_protocol_cfg(data, protocol)  # the validation set the checkpoint rule needs
    check_logger_spec(cfg.get("logger"))  # ValueError naming logger[i]
    # ValueError naming eval.<key> (the eval config, checked once here) or eval.env_source
    evaluation = EvaluationPlan.from_cfg(cfg, task=task, protocol=protocol, split=data.split)
    if cfg.eval.enabled and task.env is not None:
        check_env_source(task, evaluation.env_source)
        oracle = model.cls.oracle_keys(model.config)
        if oracle and getattr(augmenter, "trains_policy", True):  # model.oracle_inputs: a sim's true scene
            check_oracle_supply(oracle, task.placement(evaluation.env_source, int(cfg.eval.base_seed), 1.0),
                                task.name)
    return RunPlan(augmenter, task, data, training, evaluation)


def check_protocol_cfg(data: DataSettings, protocol: TrainingProtocol) -> None:
    if protocol.rule == "best_val" and data.val_fraction == 0:
        raise ValueError("eval.checkpoint=best_val needs a validation set: data.val_fraction is 0")


def write_resolved_config(cfg: DictConfig, run_dir: Path) -> Path:
    return atomic_write_text(Path(run_dir) / "config_resolved.yaml", OmegaConf.to_yaml(cfg, resolve=True))


def record_training_run(cfg: DictConfig, run_dir: Path) -> Path:
    """Add what training actually ran (``training_run``: budget, optimizer steps, epochs) to
    config_resolved.yaml, beside the configuration that asked for it."""
    record = read_training_record(run_dir)
    resolved = OmegaConf.to_container(cfg, resolve=True)
    resolved["training_run"] = {k: record[k] for k in ("budget", "optimizer_steps", "epochs_run", "epochs_equivalent")}
    return atomic_write_text(Path(run_dir) / "config_resolved.yaml", OmegaConf.to_yaml(resolved))


def route_lightning_logs_through_hydra() -> None:
    """Lightning attaches its own console handlers; under Hydra's root handlers (console + the
    job's log file) every line would print twice. Let its records propagate to root only."""
    for name in ("lightning.pytorch", "lightning.fabric", "lightning"):
        logger = logging.getLogger(name)
        if logging.getLogger().handlers:
            logger.handlers.clear()
            logger.propagate = True


def build_datamodule(plan: RunPlan, episodes):
    """The job's data module, as every job builds it, from its plan: the data settings, the
    training seed (the data order), the labels its policy trains on (``label_keys``) and the
    inputs it is given (``oracle_keys``), and the augmenter."""
    data = plan.data
    return DabiDataModule(episodes, plan.augmenter, chunk_size=data.chunk_size,
                          batch_size=data.batch_size, val_fraction=data.val_fraction,
                          split_seed=data.split_seed, num_workers=data.num_workers,
                          sampling=data.sampling, split=data.split, seed=plan.training.seed,
                          label_keys=plan.model.cls.label_keys(plan.model.config),
                          oracle_keys=plan.model.cls.oracle_keys(plan.model.config),
                          # a user's policy without an action grid: the next chunk_size frames
                          action_stride=int(getattr(plan.model.config, "action_stride", 1)))


def run_pipeline(cfg: DictConfig, run_dir: str | Path, parallel_jobs: int | None = None) -> dict | None:
    """Run one job of the study in ``run_dir``; returns the evaluation results (None if skipped).
    ``parallel_jobs``: jobs sharing the machine (default: the running Hydra launcher's n_jobs)."""
    run_dir = Path(run_dir)
    route_lightning_logs_through_hydra()
    parsed = parse_run(cfg)
    plan = plan_run(cfg, run_dir)  # ValueError naming the keys when run_dir holds another experiment
    if plan == SKIP:
        log.info("%s already holds %s for this config: skipping (resume=false trains again)",
                 run_dir, RESULTS_RELPATH)
        print(run_table(run_dir))
        return load_results(run_dir / RESULTS_RELPATH)
    torch.set_num_threads(job_threads(cfg.get("threads", "auto"),
                                      parallel_jobs if parallel_jobs is not None else launcher_jobs()))
    write_resolved_config(cfg, run_dir)
    root = prepare_recordings(cfg.source, cfg.cache_dir, task=parsed.task,
                              workers=cfg.get("record_workers", "auto"))
    try:
        episodes = load_dataset(root, progress=True)
    except RecordingError as e:
        if source_kind(cfg.source) != "sim":
            raise
        raise RecordingError(f"{e} (generated recordings: delete {root} to record them again)") from None
    # eval.scenes=demos: the trials are this run's own demos (the replay floor's too)
    evaluation = dataclasses.replace(parsed.evaluation, eval=with_demo_recordings(parsed.evaluation.eval, root))
    if not getattr(parsed.augmenter, "trains_policy", True):  # augment=replay: Table II's blind floor
        return run_blind_replay(evaluation, cfg.eval.enabled, run_dir, episodes)
    datamodule = build_datamodule(parsed, episodes)
    datamodule.setup()  # plan errors (e.g. a non-integer ratio) surface before training
    log.info("Method %s: %s", cfg.method, datamodule.train_dataset.describe())
    checkpoint = train_policy(parsed.training, datamodule, run_dir, resume=plan == RESUME)
    record_training_run(cfg, run_dir)
    if not cfg.eval.enabled:
        log.info("eval.enabled=false: skipping evaluation")
        return None
    if parsed.task.env is None:
        log.info("task %s has no env: evaluate %s on the robot", parsed.task.name, checkpoint)
        return None
    results = evaluate_run(evaluation, run_dir)  # eval.checkpoint's checkpoint, then eval.curve_steps
    print(run_table(run_dir))
    return results


def run_blind_replay(evaluation: EvaluationPlan, eval_enabled: bool, run_dir: Path, episodes) -> dict | None:
    """The ``replay`` job of a sweep: no training; the demos replayed open loop on the same
    evaluation set as every method, written where a method's results go."""
    if not eval_enabled or source_kind(evaluation.env_source) != "sim":
        log.info("augment=replay needs eval.enabled and a simulated env source: nothing to do")
        return None
    # the plan checked the eval config when it was parsed
    results = replay_checked(episodes, evaluation.env_source, evaluation.eval, run_dir / "eval",
                             method=evaluation.method, seed=evaluation.seed, task=evaluation.task)
    print(run_table(run_dir))
    return results
