"""Blind replay: the training demos' leader streams played open loop on the evaluation set.

At step ``s`` (one camera period) the env gets the demo's leader sample at tick ``R·(s+1)``, the
reference a perfect copy of the operator would send; after the demo's end its last sample is held.
No image and no state is used, so whatever this completes, a policy can complete without
looking. Trial ``t`` of object ``o`` replays the ``t``-th demo of ``o`` (cycling), or, for an object
without demos (the untrained ones), the ``t``-th demo of all (cycling). Results go to the same
``results.json`` schema as a policy's, with the replayed episode named per trial.

Like a policy's evaluation, each finished trial is journaled as it ends (``trial_journal.py``) and
a preemption signal stops the replay before the next trial, so a cut replay job resumes with only
the trials it lacks.
"""

from __future__ import annotations

import hashlib
import logging
import time
from pathlib import Path

import numpy as np
from omegaconf import DictConfig
from tqdm import tqdm

from dabi_exp.evaluation.evaluator import check_eval_cfg, make_eval_env, trial_record
from dabi_exp.evaluation.placements import eval_objects, evaluation_set
from dabi_exp.evaluation.rollout import run_trial
from dabi_exp.evaluation.trial_journal import open_journal
from dabi_exp.formats.recording import Episode
from dabi_exp.formats.results import write_results
from dabi_exp.tasks.seam import default_task
from dabi_exp.util import preemption
from dabi_exp.util.cpu_clock import CostClock
from dabi_exp.util.provenance import provenance

log = logging.getLogger(__name__)


class ReplayPolicy:
    """A "policy" that ignores its inputs and returns the demo's next leader sample."""

    camera_names: list[str] = []
    chunk_size = 1

    def __init__(self, episode: Episode, ratio: int):
        self.name = episode.name if hasattr(episode, "name") else str(episode.meta.get("object"))
        leader = np.asarray(episode.leader, dtype=np.float32)
        ticks = np.minimum(ratio * np.arange(1, len(leader) // ratio + 2), len(leader) - 1)
        self.actions = leader[ticks]
        self.step = 0

    def __call__(self, images, state) -> np.ndarray:
        a = self.actions[min(self.step, len(self.actions) - 1)]
        self.step += 1
        return a[None]


def _frames(episode: Episode) -> int:
    """Frames of the episode's first camera (robot samples per frame = the replay's ratio)."""
    return min(len(stream.t) for stream in episode.cameras.values()) if episode.cameras else 0


def demo_for_trial(episodes: list[Episode], object_name: str, trial: int) -> Episode:
    own = [ep for ep in episodes if ep.meta.get("object") == object_name]
    pool = own or list(episodes)
    return pool[trial % len(pool)]


def demos_digest(episodes: list[Episode]) -> str:
    """SHA-256 of the replayed demos in order (name, object, leader stream): what a replay's
    actions come from, as a checkpoint's hash is for a policy's."""
    h = hashlib.sha256()
    for ep in episodes:
        h.update(f"{getattr(ep, 'name', '')}|{ep.meta.get('object')}|".encode("utf-8"))
        leader = np.ascontiguousarray(np.asarray(ep.leader, dtype=np.float32))
        h.update(str(leader.shape).encode("utf-8") + leader.tobytes())
    return h.hexdigest()


def evaluate_replay(episodes: list[Episode], source_cfg: DictConfig, eval_cfg: DictConfig,
                    out_dir: str | Path, method: str, seed: int, task=None) -> dict:
    """Replay ``episodes`` on the evaluation set in the task's env (default: the config's default
    task) and write ``out_dir/results.json``; ``eval_cfg`` is checked first."""
    task = task or default_task()
    check_eval_cfg(eval_cfg, task)
    return replay_checked(episodes, source_cfg, eval_cfg, out_dir, method, seed, task)


def replay_checked(episodes: list[Episode], source_cfg: DictConfig, eval_cfg: DictConfig,
                   out_dir: str | Path, method: str, seed: int, task) -> dict:
    """:func:`evaluate_replay` for an ``eval_cfg`` already checked against ``task`` (an
    :class:`~dabi_exp.evaluation.checkpoints.EvaluationPlan` is checked when it is parsed)."""
    objects = eval_objects(eval_cfg, task)
    if not episodes:
        raise ValueError("blind replay: no demos to replay")
    env = make_eval_env(task, source_cfg, eval_cfg)
    if hasattr(env, "render"):  # no policy looks: skip the cameras where the env can
        env.render = False
    camera_hz = float(env.camera_hz)
    ratio = int(getattr(env, "ratio", 0) or round(len(episodes[0].leader) / max(1, _frames(episodes[0]))))
    max_steps = int(round(float(eval_cfg.max_seconds) * camera_hz))
    stall = eval_cfg.get("stall_seconds")
    stall_steps = int(round(float(stall) * camera_hz)) if stall else None
    results = {"method": method, "seed": int(seed), **task.results_fields(),
               "baseline": "blind replay of the training demos",
               "placement_seed": eval_cfg.get("placement_seed"), "objects": [],
               # the code that replayed (no training): so an archive can refuse uncommitted code here too
               "provenance": provenance()}
    t0 = time.perf_counter()
    clock = CostClock().start()  # the replay job's own cost record, as a trained job's evaluation has
    out_dir = Path(out_dir)
    plan = evaluation_set(source_cfg, eval_cfg, seed, objects, task=task)  # object-major
    journal, finished = open_journal(out_dir, {"replayed_demos": demos_digest(episodes), "method": method,
                                               "seed": int(seed), "task": task.name},
                                     source_cfg, eval_cfg, len(plan))
    records = {index: entry["record"] for index, entry in finished.items()}
    bar = tqdm(total=len(plan), initial=len(records), desc=f"replay {method}", unit="trial")
    try:
        for index, spec in enumerate(plan):
            if index in records:
                continue
            # a preemption signal stops the replay between trials (the finished ones are journaled)
            preemption.check(f"{len(records)} of {len(plan)} trials are journaled in {journal.dir}")
            demo = demo_for_trial(episodes, spec.object_name, spec.trial)
            policy = ReplayPolicy(demo, ratio)
            # A demo replayed to its end needs no stall limit shorter than the demo itself.
            outcome = run_trial(env, policy, None, spec.object_name, spec.seed, max_steps,
                                None if stall_steps is None else max(stall_steps, len(policy.actions)),
                                stage_order=task.stages)
            records[index] = {**trial_record(outcome, {"trial": spec.trial, "placement": spec.placement}),
                              "replayed": policy.name, "replayed_object": str(demo.meta.get("object"))}
            journal.write(index, spec.object_name, spec.trial, records[index], [])
            bar.update()
        bar.close()
    finally:
        env.close()
    for name in objects:
        obj = task.objects[name]
        results["objects"].append({"object": name, "trained": obj.trained, "label": obj.label,
                                   "trials": [records[i] for i, spec in enumerate(plan)
                                              if spec.object_name == name]})
    wall = time.perf_counter() - t0
    results["timing"] = {"wall_seconds": round(wall, 2), "cpu_seconds": round(clock.cpu_seconds(), 2)}
    write_results(results, out_dir / "results.json")
    journal.clear()  # results.json holds every trial now
    n = sum(len(o["trials"]) for o in results["objects"])
    full = sum(t["stages"][task.stages[-1]] for o in results["objects"] for t in o["trials"])
    log.info("Blind replay: %d/%d trials complete the task (%.1f s)", full, n, wall)
    return results
