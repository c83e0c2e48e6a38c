"""`python -m dabi_exp.evaluate checkpoint=PATH [overrides]`: rollouts of a trained policy.

Writes ``<run>/eval/results.json`` (or ``out_dir``) and prints the run's per-stage table.
"""

from __future__ import annotations

import logging
import sys
from pathlib import Path

import hydra
from omegaconf import DictConfig, OmegaConf

from dabi_exp.formats.recording import RecordingError
from dabi_exp.tasks.seam import Task, check_env_source, env_source_cfg
from dabi_exp.util import preemption
from dabi_exp.util.config_dir import CONF_DIR
from dabi_exp.util.config_values import check_seed, check_threads
from dabi_exp.util.threads import job_threads, launcher_jobs

log = logging.getLogger(__name__)


def run_dir_of(checkpoint: Path) -> Path | None:
    """``<run>/checkpoints/x.ckpt`` -> ``<run>`` when that looks like a run dir."""
    run = checkpoint.parent.parent
    return run if checkpoint.parent.name == "checkpoints" else None


def training_seed(trained: DictConfig | None, given) -> int:
    """The training seed the results name: the run's own (its ``config_resolved.yaml``), as its
    method is, since the training seed is the unit of replication and an evaluation draws nothing
    from it; ``seed=`` only for a checkpoint without a run config."""
    if trained is not None and trained.get("seed") is not None:
        return int(trained.seed)
    return int(given)


def evaluate(cfg: DictConfig) -> dict:
    # lazy: the evaluation stack (about 100 modules) would slow the app's --help and config errors
    from dabi_exp.evaluation.evaluator import evaluate_checkpoint
    from dabi_exp.report import run_table

    check_seed(cfg.get("seed", 0))
    check_threads(cfg.get("threads", "auto"))
    checkpoint = Path(str(cfg.checkpoint)).expanduser()
    if not checkpoint.is_file():
        raise ValueError(f"checkpoint={checkpoint}: no such file")
    run = run_dir_of(checkpoint)
    source_cfg, method, task_cfg, trained = cfg.source, "policy", cfg.task, None
    if run is not None and (run / "config_resolved.yaml").is_file():
        trained = OmegaConf.load(run / "config_resolved.yaml")
        method = str(trained.get("method", method))
        task_cfg = trained.get("task", task_cfg)  # the task the policy was trained for
        if cfg.use_run_source:
            source_cfg = trained.source
    task = Task.from_cfg(task_cfg)
    out_dir = Path(str(cfg.out_dir)) if cfg.out_dir else (run / "eval" if run else checkpoint.parent / "eval")
    if cfg.eval.get("real"):  # eval=real: the operator scores real trials (no rollouts, unless eval.robot=sim)
        return score_real(cfg, checkpoint, source_cfg, task, out_dir, method)
    source_cfg = env_source_cfg(source_cfg, cfg.eval)
    check_env_source(task, source_cfg)  # e.g. a source=real run: eval.env_source=sim
    import torch

    torch.set_num_threads(job_threads(cfg.get("threads", "auto"), launcher_jobs()))
    eval_cfg = cfg.eval
    if str(eval_cfg.get("scenes", "fixed")) == "demos" and not eval_cfg.get("demo_recordings"):
        # lazy, as in evaluate() above
        from dabi_exp.evaluation.evaluator import with_demo_recordings
        from dabi_exp.source.prepare import prepare_recordings

        # the demos the policy trained on: its run's source, recorded (or found) in the cache
        trained_source = trained.source if trained is not None else cfg.source
        eval_cfg = with_demo_recordings(eval_cfg, prepare_recordings(trained_source, cfg.cache_dir, task=task))
    results = evaluate_checkpoint(checkpoint, source_cfg, eval_cfg, out_dir, method=method, seed=training_seed(trained, cfg.seed),
                                  task=task)
    # the table of this evaluation: its run dir when results sit in <run>/eval/, else the file itself
    print(run_table(out_dir.parent if out_dir.name == "eval" else out_dir / "results.json", write_files=False))
    return results


def score_real(cfg: DictConfig, checkpoint: Path, source_cfg, task, out_dir: Path, method: str) -> dict:
    """``eval=real``: the trial list scored at the terminal or from ``eval.sheet``
    (:mod:`dabi_exp.evaluation.real_trials`), then this run's table."""
    # lazy: the evaluation stack (about 100 modules) would slow the app's --help and config errors
    from dabi_exp.evaluation.real_trials import score_real_trials
    from dabi_exp.report import run_table

    if cfg.eval.get("robot", "external") == "sim" and cfg.eval.get("sheet") is None:
        import torch

        source_cfg = env_source_cfg(source_cfg, cfg.eval)
        check_env_source(task, source_cfg)
        torch.set_num_threads(job_threads(cfg.get("threads", "auto"), launcher_jobs()))
    results = score_real_trials(checkpoint, source_cfg, cfg.eval, out_dir, method=method, seed=int(cfg.seed), task=task)
    print(run_table(out_dir.parent if out_dir.name == "eval" else out_dir / "results.json", write_files=False))
    return results


@hydra.main(config_path=str(CONF_DIR), config_name="evaluate", version_base="1.3")
def main(cfg: DictConfig) -> None:
    preemption.install()  # SIGTERM/SIGUSR1/SIGUSR2: stop between trials, exit for requeue
    try:
        evaluate(cfg)
    except preemption.Preempted as e:  # finished trials are journaled: the same command resumes
        log.warning("%s", e)
        sys.exit(preemption.REQUEUE_EXIT)
    except (RecordingError, ValueError) as e:
        log.error("%s", e)
        sys.exit(2)


if __name__ == "__main__":
    main()
