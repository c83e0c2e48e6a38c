"""Evaluate a trained policy: every object x trial in the sim -> ``eval/results.json``.

Trial seeds are ``eval.base_seed + 1000 * seed + trial``: disjoint from the demo seeds (all below
``base_seed``), moved by the top-level training seed, and identical across methods so every
method faces the same object poses.
"""

from __future__ import annotations

import logging
import time
from pathlib import Path

import numpy as np
from omegaconf import DictConfig
from tqdm import tqdm

from dabi_exp.evaluation.preflight import preflight
from dabi_exp.evaluation.rollout import run_trial
from dabi_exp.evaluation.video import RolloutVideo
from dabi_exp.results import write_results
from dabi_exp.task import Task, default_task

log = logging.getLogger(__name__)


def eval_objects(eval_cfg: DictConfig, task: Task) -> list[str]:
    """``eval.objects`` checked against the task; null = every object of the task, in its order."""
    objects = eval_cfg.get("objects")
    return task.object_names if objects is None else task.check_objects(objects, "eval.objects")


def check_eval_cfg(eval_cfg: DictConfig, task: Task | None = None) -> None:
    eval_objects(eval_cfg, task or default_task())
    if int(eval_cfg.trials) < 1:
        raise ValueError(f"eval.trials must be >= 1, got {eval_cfg.trials}")
    if float(eval_cfg.max_seconds) <= 0:
        raise ValueError(f"eval.max_seconds must be positive, got {eval_cfg.max_seconds}")
    if not 0 <= float(eval_cfg.ensemble_m):
        raise ValueError(f"eval.ensemble_m must be >= 0, got {eval_cfg.ensemble_m}")
    eval_envs(eval_cfg)


def trial_seed(eval_cfg: DictConfig, seed: int, trial: int) -> int:
    return int(eval_cfg.base_seed) + 1000 * int(seed) + int(trial)


def evaluate_checkpoint(checkpoint: str | Path, source_cfg: DictConfig, eval_cfg: DictConfig,
                        out_dir: str | Path, method: str, seed: int, task: Task | None = None) -> dict:
    """Run every rollout in the task's env (default: Put-in-Drawer) built with ``source_cfg`` and
    write ``out_dir/results.json``; returns the results dict."""
    from dabi_exp.policy.inference import load_policy

    task = task or default_task()
    check_eval_cfg(eval_cfg, task)
    policy = load_policy(checkpoint, device=str(eval_cfg.get("device", "cpu")))
    return evaluate_policy(policy, source_cfg, eval_cfg, out_dir, method, seed, checkpoint=str(checkpoint),
                           task=task)


def eval_envs(eval_cfg: DictConfig) -> int:
    from dabi_exp.config_values import need_int

    return int(need_int(eval_cfg.get("envs", 1), "eval.envs", 1))


def evaluate_policy(policy, source_cfg: DictConfig, eval_cfg: DictConfig, out_dir: str | Path,
                    method: str, seed: int, checkpoint: str = "the policy", task: Task | None = None) -> dict:
    """:func:`evaluate_checkpoint` for a loaded policy (``policy(images, state)`` and, for
    ``eval.envs`` > 1, ``policy.predict_batch(images, states)``)."""
    from dabi_exp.evaluation.lockstep import run_lockstep
    from dabi_exp.policy.inference import TemporalEnsembler
    from dabi_exp.provenance import provenance

    task = task or default_task()
    check_eval_cfg(eval_cfg, task)
    out_dir = Path(out_dir)
    n_envs = eval_envs(eval_cfg)
    env = task.make_env(source_cfg)
    envs = [env]
    camera_hz = float(env.camera_hz)  # one step() per camera frame
    max_steps = int(round(float(eval_cfg.max_seconds) * camera_hz))
    stall = eval_cfg.get("stall_seconds")
    stall_steps = int(round(float(stall) * camera_hz)) if stall else None
    video_trials = set(int(v) for v in (eval_cfg.get("video_trials") or []))
    objects = eval_objects(eval_cfg, task)
    trials = int(eval_cfg.trials)
    results = {"method": method, "seed": int(seed), **task.results_fields(), "checkpoint": str(checkpoint),
               "objects": [],
               # evaluation's code/torch/threads, and training's as stored in the checkpoint
               "provenance": {**provenance(), "training": getattr(policy, "provenance", None)}}
    latencies: list[float] = []
    t0 = time.perf_counter()
    errored = 0

    def make_ensembler():
        return TemporalEnsembler(policy.chunk_size, m=float(eval_cfg.ensemble_m)) \
            if eval_cfg.temporal_ensemble else None

    def video_of(name: str, trial: int):
        return RolloutVideo(out_dir / "videos" / f"{name}_trial{trial}.mp4", policy.camera_names,
                            camera_hz) if trial in video_trials else None

    try:
        if objects:  # a mismatched checkpoint fails here, not as a 0 % table
            preflight(env, policy, objects[0], trial_seed(eval_cfg, seed, 0), checkpoint=str(checkpoint))
        bar = tqdm(total=len(objects) * trials, desc=f"evaluate {method}", unit="trial")
        specs = [{"object": name, "trial": trial, "seed": trial_seed(eval_cfg, seed, trial)}
                 for name in objects for trial in range(trials)]
        if n_envs > 1:
            envs += [task.make_env(source_cfg) for _ in range(min(n_envs, len(specs)) - 1)]
            for spec in specs:
                spec["frame_sink"] = video_of(spec["object"], spec["trial"])

            def done(index, outcome):
                sink = specs[index].get("frame_sink")
                if sink is not None:
                    sink.close()
                bar.set_postfix(object=specs[index]["object"], reached=_reached(outcome.stages), refresh=False)
                bar.update()

            outcomes = run_lockstep(envs, policy, specs, make_ensembler, max_steps, stall_steps, on_done=done,
                                    stage_order=task.stages)
        else:
            outcomes = []
            for spec in specs:
                video = video_of(spec["object"], spec["trial"])
                outcome = run_trial(env, policy, make_ensembler(), spec["object"], spec["seed"],
                                    max_steps, stall_steps, frame_sink=video, stage_order=task.stages)
                if video is not None:
                    video.close()
                outcomes.append(outcome)
                bar.set_postfix(object=spec["object"], reached=_reached(outcome.stages), refresh=False)
                bar.update()
        for o, name in enumerate(objects):  # specs are object-major: this object's trials in order
            spec = task.objects[name]
            entry = {"object": name, "trained": spec.trained, "label": spec.label, "trials": []}
            for outcome in outcomes[o * trials:(o + 1) * trials]:
                latencies.extend(outcome.inference_ms)
                errored += outcome.error is not None
                entry["trials"].append(outcome.as_json())
            results["objects"].append(entry)
        bar.close()
    finally:
        for e in envs:
            e.close()
    wall = time.perf_counter() - t0
    n_trials = len(objects) * trials
    # trials a sim step ended with an exception (each trial's "error" says which): they count as
    # failed at the stage reached, and the table names them
    results["errored_trials"] = errored
    if errored:
        log.warning("Evaluation: %d of %d trials ended by an exception in a sim step (see 'error' "
                    "in %s)", errored, n_trials, out_dir / "results.json")
    lat = np.asarray(latencies) if latencies else np.zeros(1)
    results["timing"] = {
        "wall_seconds": round(wall, 2),
        "rollouts_per_minute": round(60.0 * n_trials / wall, 2) if wall > 0 else None,
        "inference_ms_mean": round(float(lat.mean()), 3),
        "inference_ms_p95": round(float(np.percentile(lat, 95)), 3),
        "camera_period_ms": round(1e3 / camera_hz, 3),
        # lock-step envs: with N > 1 one batched policy call answers N trials, and each trial's
        # inference time is that whole call
        "envs": len(envs),
    }
    write_results(results, out_dir / "results.json")
    log.info("Evaluation: %d trials in %.1f s (%.1f rollouts/min), inference %.2f ms/step mean",
             n_trials, wall, results["timing"]["rollouts_per_minute"] or 0, lat.mean())
    return results


def _reached(stages: dict) -> str:
    done = [s for s, ok in stages.items() if ok]
    return done[-1] if done else "none"
