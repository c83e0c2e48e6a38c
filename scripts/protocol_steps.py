"""Print the optimizer steps each method gets under each protocol (no training).

Composes the real configs of each experiment for each method, loads its recordings (recorded
and cached on first use, like the train app does), builds the method's training data exactly as
``python -m dabi_exp.train`` would, and prints what ``trainer.budget`` makes of it.

    python scripts/protocol_steps.py                                  # table2_act and table2_equal
    python scripts/protocol_steps.py table2_act --methods downsample dabi
    python scripts/protocol_steps.py table2_quick --set trainer.budget=epochs trainer.epochs=100

With ``--step-seconds`` and ``--trial-seconds`` (measured per job at the thread count you will
run), it also prints each protocol's cost for ``--seeds`` seeds: optimizer steps and rollouts
(the primary checkpoint plus every distinct ``eval.curve_steps`` point), in job-hours and in
wall hours on ``--cores`` parallel one-thread jobs.

Columns: items per epoch (frames, or (episode, copy) pairs with data.sampling=episodes), optimizer
steps per epoch (last partial batch kept), optimizer steps of the whole budget, and the epochs
those steps are -- over the method's own items, and over its frames.
"""

from __future__ import annotations

import argparse
import logging
from pathlib import Path


DEFAULT_METHODS = ["downsample", "forward", "dabi", "noise", "nearest", "replay"]


def conf_dir() -> Path:
    from dabi_exp.util.config_dir import CONF_DIR

    return CONF_DIR


def compose_cfg(overrides: list[str]):
    from hydra import compose, initialize_config_dir
    from hydra.core.global_hydra import GlobalHydra
    from hydra.core.hydra_config import HydraConfig

    GlobalHydra.instance().clear()
    with initialize_config_dir(config_dir=str(conf_dir()), version_base="1.3"):
        cfg = compose("config", overrides=overrides, return_hydra_config=True)
    HydraConfig.instance().set_config(cfg)  # ${hydra:...} (method, cache_dir) resolve as in the app
    return cfg


def plan(cfg):
    from omegaconf import OmegaConf

    from dabi_exp.data import DabiDataModule
    from dabi_exp.data.sampling import steps_per_epoch
    from dabi_exp.run.pipeline import check_config
    from dabi_exp.policy.budget import plan_budget, pop_budget_keys
    from dabi_exp.formats.recording import load_dataset
    from dabi_exp.source import prepare_recordings

    augmenter = check_config(cfg)
    if not getattr(augmenter, "trains_policy", True):
        return None, 0, 0  # the replay floor: rollouts only
    episodes = load_dataset(prepare_recordings(cfg.source, cfg.cache_dir))
    dm = DabiDataModule(episodes, augmenter, chunk_size=cfg.data.chunk_size, batch_size=cfg.data.batch_size,
                        val_fraction=cfg.data.val_fraction, split_seed=cfg.data.split_seed,
                        sampling=str(cfg.data.sampling), split=str(cfg.data.split), seed=int(cfg.seed))
    budget = pop_budget_keys(OmegaConf.to_container(cfg.trainer, resolve=True))
    budget = plan_budget(budget, dm.epoch_items(), str(cfg.data.sampling), int(cfg.data.batch_size))
    frame_epoch = steps_per_epoch(len(dm.train_dataset), int(cfg.data.batch_size))
    return budget, frame_epoch, len(dm.train_dataset)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("experiments", nargs="*", default=["table2_act", "table2_equal"])
    ap.add_argument("--methods", nargs="+", default=DEFAULT_METHODS)
    ap.add_argument("--set", nargs="*", default=[], help="extra overrides for every experiment")
    ap.add_argument("--seeds", type=int, default=6)
    ap.add_argument("--step-seconds", type=float, help="measured seconds per optimizer step of one job")
    ap.add_argument("--trial-seconds", type=float, help="measured seconds per evaluation rollout")
    ap.add_argument("--cores", type=int, default=2, help="parallel one-thread jobs")
    args = ap.parse_args()
    from omegaconf import OmegaConf
    from hydra.errors import MissingConfigException

    available = []
    for m in args.methods:
        try:
            compose_cfg([f"augment={m}"])
            available.append(m)
        except MissingConfigException:
            print(f"(augment={m} is not in this checkout's configs: skipped)")
    logging.basicConfig(level=logging.WARNING)
    head = (f"{'experiment':<14} {'method':<11} {'budget':<7} {'sampling':<9} {'split':<9} {'items/ep':>8} "
            f"{'steps/ep':>8} {'opt steps':>9} {'epochs':>8} {'frame-epochs':>12}")
    print(head)
    print("-" * len(head))
    totals = {}
    from dabi_exp.evaluation.placements import eval_objects  # eval.objects: null = the task's
    from dabi_exp.tasks.seam import Task

    for experiment in args.experiments:
        for method in available:
            cfg = compose_cfg([f"experiment={experiment}", f"augment={method}", *args.set])
            b, frame_epoch, frames = plan(cfg)
            per_eval = len(eval_objects(cfg.eval, Task.from_cfg(cfg.task))) * int(cfg.eval.trials)
            steps_run, trials = 0, per_eval
            if b is None:
                print(f"{experiment:<14} {method:<11} {'-':<7} {'-':<9} {'-':<9} {'-':>8} {'-':>8} {0:>9} "
                      f"{'-':>8} {'-':>12}")
            if b is not None:
                steps_run = b.planned_steps
                curve = [s for s in OmegaConf.to_container(cfg.eval.curve_steps) if s <= b.planned_steps]
                extra = [s for s in curve if s != b.planned_steps or cfg.eval.checkpoint != "last"]
                trials = per_eval * (1 + len(set(extra)))
            t = totals.setdefault(experiment, [0, 0])
            t[0] += args.seeds * steps_run
            t[1] += args.seeds * trials
            if b is None:
                continue
            epochs = b.planned_steps / b.steps_per_epoch
            print(f"{experiment:<14} {method:<11} {b.budget:<7} {b.sampling:<9} {str(cfg.data.split):<9} "
                  f"{b.epoch_items:>8} {b.steps_per_epoch:>8} {b.planned_steps:>9} {epochs:>8.1f} "
                  f"{b.planned_steps / frame_epoch:>12.2f}")
    print()
    for experiment, (steps, trials) in totals.items():
        line = f"{experiment}: {args.seeds} seeds -> {steps} optimizer steps, {trials} rollouts"
        if args.step_seconds and args.trial_seconds:
            job_h = (steps * args.step_seconds + trials * args.trial_seconds) / 3600
            line += (f" = {job_h:.1f} job-hours at {args.step_seconds} s/step and {args.trial_seconds} s/rollout"
                     f" = {job_h / args.cores:.1f} h wall on {args.cores} parallel jobs")
        print(line)


if __name__ == "__main__":
    main()
