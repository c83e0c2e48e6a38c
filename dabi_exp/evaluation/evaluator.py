"""Evaluate a trained policy: every object x trial in the sim -> ``eval/results.json``.

Trials come from the fixed evaluation set (``dabi_exp.evaluation.placements``): seeds
``eval.base_seed + 1e6 * eval.placement_seed + 1000 * object + trial``, disjoint from the demo
seeds and identical across methods and training seeds, so every run faces the same placements;
each trial in results.json records its placement.
"""

from __future__ import annotations

import logging
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from omegaconf import DictConfig, OmegaConf
from tqdm import tqdm

from dabi_exp.evaluation.lockstep import run_lockstep
from dabi_exp.evaluation.placements import (  # noqa: F401 - eval_objects, trial_seed: used by importers
    check_oracle_supply,
    check_placement_cfg,
    eval_objects,
    evaluation_set,
    trial_seed,
)
from dabi_exp.evaluation.preflight import preflight
from dabi_exp.evaluation.rollout import run_trial
from dabi_exp.evaluation.trial_journal import open_journal
from dabi_exp.evaluation.video import RolloutVideo
from dabi_exp.formats.results import write_results
from dabi_exp.tasks.seam import Task, default_task
from dabi_exp.util import preemption
from dabi_exp.util.config_values import need_int
from dabi_exp.util.cpu_clock import CostClock
from dabi_exp.util.provenance import provenance

log = logging.getLogger(__name__)


def make_eval_env(task: Task, source_cfg, eval_cfg: DictConfig):
    """The task's env; a sim env widens its placement ranges by ``eval.placement_range`` (other
    task envs have no placements to widen)."""
    env = task.make_env(source_cfg)
    if hasattr(env, "placement_range"):
        # the demos' own scenes are drawn at range 1 (their seeds give their placements)
        demos = str(eval_cfg.get("scenes", "fixed")) == "demos"
        env.placement_range = 1.0 if demos else float(eval_cfg.get("placement_range", 1.0))
    if not bool(eval_cfg.get("follower_force", True)):
        if not hasattr(env, "force_channel"):
            raise ValueError(f"eval.follower_force=false: the {task.name} env has no force channel to turn off")
        env.force_channel = False
    return env


def trial_record(outcome, spec: dict) -> dict:
    """One trial of results.json: the outcome, its index and (sim) its placement."""
    out = {**outcome.as_json(), "trial": spec["trial"]}
    if spec.get("placement") is not None:
        out["placement"] = spec["placement"]
    return out


def check_eval_cfg(eval_cfg: DictConfig, task: Task | None = None) -> None:
    eval_objects(eval_cfg, task or default_task())
    if int(eval_cfg.trials) < 1:
        raise ValueError(f"eval.trials must be >= 1, got {eval_cfg.trials}")
    if float(eval_cfg.max_seconds) <= 0:
        raise ValueError(f"eval.max_seconds must be positive, got {eval_cfg.max_seconds}")
    if not np.isfinite(float(eval_cfg.ensemble_m)) or abs(float(eval_cfg.ensemble_m)) > 1:
        raise ValueError(f"eval.ensemble_m must be a number in [-1, 1] (weights exp(-m*i), oldest first), "
                         f"got {eval_cfg.ensemble_m}")
    eval_envs(eval_cfg)
    check_placement_cfg(eval_cfg)
    check_execution_cfg(eval_cfg)


def check_execution_cfg(eval_cfg: DictConfig, chunk_size: int | None = None) -> None:
    """``eval.execute_k`` (chunk execution) and ``eval.ensemble_last`` (ensembling over the newest
    N chunks): each needs its mode, and (once the policy is known) fits its chunk."""
    k, last = eval_cfg.get("execute_k"), eval_cfg.get("ensemble_last")
    if k is not None:
        k = need_int(k, "eval.execute_k", 1)
        if eval_cfg.temporal_ensemble:
            raise ValueError("eval.execute_k (execute k actions of each chunk open loop) needs "
                             "eval.temporal_ensemble=false")
        if chunk_size is not None and k > chunk_size:
            raise ValueError(f"eval.execute_k={k} is longer than the policy's chunk ({chunk_size} actions)")
    if last is not None:
        last = need_int(last, "eval.ensemble_last", 1)
        if not eval_cfg.temporal_ensemble:
            raise ValueError("eval.ensemble_last (ensemble the newest N chunks) needs eval.temporal_ensemble=true")
        if chunk_size is not None and last > chunk_size:
            raise ValueError(f"eval.ensemble_last={last} is more chunks than overlap a step ({chunk_size})")
    for key in ("follower_force",):
        if not isinstance(eval_cfg.get(key, True), bool):
            raise ValueError(f"eval.{key} must be true or false, got {eval_cfg.get(key)!r}")


def with_demo_recordings(eval_cfg: DictConfig, recordings_root) -> DictConfig:
    """``eval_cfg`` with ``demo_recordings`` set to the run's own recordings when ``eval.scenes``
    is ``demos`` and none is named (unchanged otherwise)."""
    if str(eval_cfg.get("scenes", "fixed")) != "demos" or eval_cfg.get("demo_recordings"):
        return eval_cfg
    out = OmegaConf.merge(eval_cfg, {"demo_recordings": str(recordings_root)})
    return out


def make_executor(eval_cfg: DictConfig, chunk_size: int):
    """How a trial turns chunks into actions: ACT's temporal ensembling (over the newest
    ``eval.ensemble_last`` chunks, or all), ``eval.execute_k`` actions of each chunk open loop, or
    (None) the first action of every chunk."""
    # lazy: dabi_exp.policy loads torch/lightning; real_trials imports this module to score a sheet, which needs neither
    from dabi_exp.policy.inference import ChunkExecutor, TemporalEnsembler

    if eval_cfg.temporal_ensemble:
        return TemporalEnsembler(chunk_size, m=float(eval_cfg.ensemble_m), last=eval_cfg.get("ensemble_last"))
    k = eval_cfg.get("execute_k")
    return ChunkExecutor(chunk_size, int(k)) if k is not None else None


def evaluate_checkpoint(checkpoint: str | Path, source_cfg: DictConfig, eval_cfg: DictConfig,
                        out_dir: str | Path, method: str, seed: int, task: Task | None = None) -> dict:
    """Run every rollout in the task's env (default: the config's default task) built with
    ``source_cfg`` and write ``out_dir/results.json``; returns the results dict. ``eval_cfg`` is
    checked first, then the checkpoint's SHA-256 sidecar (ValueError naming a corrupt file), and
    finished trials of an interrupted evaluation of the same checkpoint and settings are reused
    (``trial_journal.py``)."""
    task = task or default_task()
    check_eval_cfg(eval_cfg, task)
    return evaluate_checked_checkpoint(checkpoint, source_cfg, eval_cfg, out_dir, method, seed, task)


def evaluate_checked_checkpoint(checkpoint: str | Path, source_cfg: DictConfig, eval_cfg: DictConfig,
                                out_dir: str | Path, method: str, seed: int, task: Task) -> dict:
    """:func:`evaluate_checkpoint` for an ``eval_cfg`` already checked against ``task`` (an
    :class:`~dabi_exp.evaluation.checkpoints.EvaluationPlan` is checked when it is parsed)."""
    # lazy: dabi_exp.policy loads torch/lightning; real_trials imports this module to score a sheet, which needs neither
    from dabi_exp.policy.checkpoints import sha256_of, verify_checksum
    from dabi_exp.policy.inference import load_policy

    if eval_cfg.get("via_server"):  # the policy in a server process, the sim as the robot (hil.py)
        # lazy: hil imports this module (a cycle), and torch through dabi_exp.policy
        from dabi_exp.evaluation.hil import evaluate_via_server

        return evaluate_via_server(checkpoint, source_cfg, eval_cfg, out_dir, method, seed, task=task)
    if Path(checkpoint).is_file():
        corrupt = verify_checksum(checkpoint)
        if corrupt:
            raise ValueError(f"{checkpoint}: {corrupt}; not evaluated (retrain, or restore the file)")
    policy = load_policy(checkpoint, device=str(eval_cfg.get("device", "cpu")))
    return run_evaluation(policy, source_cfg, eval_cfg, out_dir, method, seed, checkpoint=str(checkpoint),
                          task=task, weights_id=sha256_of(checkpoint))


def eval_envs(eval_cfg: DictConfig) -> int:
    return int(need_int(eval_cfg.get("envs", 1), "eval.envs", 1))


def evaluate_policy(policy, source_cfg: DictConfig, eval_cfg: DictConfig, out_dir: str | Path,
                    method: str, seed: int, checkpoint: str = "the policy", task: Task | None = None,
                    weights_id: str | None = None, trial_runner=None) -> dict:
    """:func:`evaluate_checkpoint` for a loaded policy (``policy(images, state)`` and, for
    ``eval.envs`` > 1, ``policy.predict_batch(images, states)``): ``eval_cfg`` is checked, then
    :func:`run_evaluation` rolls it out."""
    task = task or default_task()
    check_eval_cfg(eval_cfg, task)
    return run_evaluation(policy, source_cfg, eval_cfg, out_dir, method, seed, checkpoint=checkpoint,
                          task=task, weights_id=weights_id, trial_runner=trial_runner)


@dataclass
class _Evaluation:
    """One evaluation once it is set up: its envs and trials, the journal of trials already
    finished, and the results fields known before any trial runs."""

    policy: object
    task: Task
    source_cfg: DictConfig
    eval_cfg: DictConfig
    out_dir: Path
    method: str
    checkpoint: str
    envs: list
    camera_hz: float
    max_steps: int
    stall_steps: int | None
    video_trials: set
    plan: list  # EvalTrial, object-major, the same for every method and seed
    specs: list[dict]  # one per trial: object, trial, seed, placement
    objects: list[str]  # the objects that have trials, in order
    oracle_inputs: tuple
    results: dict
    journal: object | None
    finished: dict[int, dict]  # trials reused from the journal, by index
    entries: dict[int, dict] = field(default_factory=dict)  # every finished trial, by index
    batch_rows: int = 1

    @property
    def todo(self) -> list[int]:
        return [i for i in range(len(self.specs)) if i not in self.finished]

    def make_executor(self):
        return make_executor(self.eval_cfg, int(self.policy.chunk_size))

    def video_of(self, name: str, trial: int):
        return RolloutVideo(self.out_dir / "videos" / f"{name}_trial{trial}.mp4", self.policy.camera_names,
                            self.camera_hz) if trial in self.video_trials else None

    def record(self, index: int, outcome) -> None:
        spec = self.specs[index]
        self.entries[index] = {"record": trial_record(outcome, spec), "inference_ms": list(outcome.inference_ms)}
        if self.journal is not None:  # atomically, as it ends: a kill loses at most the running trials
            self.journal.write(index, spec["object"], spec["trial"], self.entries[index]["record"],
                               outcome.inference_ms)

    def check_preemption(self) -> None:
        """A preemption signal stops the evaluation here, every finished trial journaled."""
        preemption.check(f"{len(self.entries)} of {len(self.specs)} trials are journaled in "
                         f"{self.out_dir / 'trials'}")


def set_up_evaluation(policy, source_cfg: DictConfig, eval_cfg: DictConfig, out_dir: str | Path,
                      method: str, seed: int, checkpoint: str, task: Task,
                      weights_id: str | None) -> _Evaluation:
    """The env, the evaluation set, the journal and the results header; nothing rolled out yet."""
    check_execution_cfg(eval_cfg, int(policy.chunk_size))
    out_dir = Path(out_dir)
    env = make_eval_env(task, source_cfg, eval_cfg)
    camera_hz = float(env.camera_hz)  # one step() per camera frame
    stall = eval_cfg.get("stall_seconds")
    plan = evaluation_set(source_cfg, eval_cfg, seed, eval_objects(eval_cfg, task), task=task)
    # model.oracle_inputs: each trial hands the policy its true values (from its scene at reset)
    oracle_inputs = tuple(getattr(policy, "oracle_inputs", ()) or ())
    results = {"method": method, "seed": int(seed), **task.results_fields(), "checkpoint": str(checkpoint),
               "objects": [], "placement_seed": eval_cfg.get("placement_seed"),
               # evaluation's code/torch/threads, and training's as stored in the checkpoint
               "provenance": {**provenance(), "training": getattr(policy, "provenance", None)}}
    if oracle_inputs:  # a diagnostic run says so (fields are only ever added)
        results["oracle_inputs"] = list(oracle_inputs)
    specs = [{"object": t.object_name, "trial": t.trial, "seed": t.seed, "placement": t.placement}
             for t in plan]
    journal, finished = None, {}
    if weights_id is not None:
        journal, finished = open_journal(out_dir, {"weights": weights_id, "method": method, "seed": int(seed),
                                                   "task": task.name}, source_cfg, eval_cfg, len(specs))
    return _Evaluation(
        policy=policy, task=task, source_cfg=source_cfg, eval_cfg=eval_cfg, out_dir=out_dir, method=method,
        checkpoint=str(checkpoint), envs=[env], camera_hz=camera_hz,
        max_steps=int(round(float(eval_cfg.max_seconds) * camera_hz)),
        stall_steps=int(round(float(stall) * camera_hz)) if stall else None,
        video_trials=set(int(v) for v in (eval_cfg.get("video_trials") or [])),
        plan=plan, specs=specs,
        # the objects that have trials, in order (eval.scenes=demos: only those with demos)
        objects=list(dict.fromkeys(t.object_name for t in plan)),
        oracle_inputs=oracle_inputs, results=results, journal=journal, finished=finished,
        entries=dict(finished),
        # the batched call's row count, fixed by the evaluation set (not by what a resumed run has left)
        batch_rows=min(eval_envs(eval_cfg), max(1, len(specs))))


def run_trials(ev: _Evaluation, trial_runner=None) -> None:
    """Roll out every trial the journal lacks: ``eval.envs`` > 1 in lock-step (one batched policy
    call per camera step), else one at a time (``trial_runner``, default :func:`run_trial`).
    Either way each finished trial goes through the same steps: recorded (and journaled),
    counted on the progress bar, then a preemption check."""
    env, plan, policy, task = ev.envs[0], ev.plan, ev.policy, ev.task
    if ev.oracle_inputs and plan:  # refused before any trial where there is no true scene to read
        check_oracle_supply(ev.oracle_inputs, plan[0].placement, task.name)
        if not callable(getattr(env, "placement_record", None)):
            check_oracle_supply(ev.oracle_inputs, None, task.name)
    if trial_runner is not None and ev.oracle_inputs:
        raise ValueError("eval.via_server: a policy with model.oracle_inputs (a sim-only "
                         "diagnostic) cannot be served; evaluate it in-process")
    if ev.objects:  # a mismatched checkpoint fails here, not as a 0 % table
        preflight(env, policy, ev.objects[0], plan[0].seed, checkpoint=ev.checkpoint, oracle_inputs=ev.oracle_inputs)
    todo = ev.todo
    pending = [ev.specs[i] for i in todo]
    bar = tqdm(total=len(ev.specs), initial=len(ev.finished), desc=f"evaluate {ev.method}", unit="trial")

    def finished(k: int, outcome) -> None:  # trial pending[k] ended
        sink = pending[k].pop("frame_sink", None)
        if sink is not None:
            sink.close()
        ev.record(todo[k], outcome)
        bar.set_postfix(object=pending[k]["object"], reached=_reached(outcome.stages), refresh=False)
        bar.update()
        # in lock-step the trials still running are rolled out again on resume, to the same
        # result (padded batches); one at a time, none is running. After the last trial there is
        # nothing left to save by stopping: results.json is written instead of a requeue
        if len(ev.entries) < len(ev.specs):
            ev.check_preemption()

    try:
        ev.check_preemption()  # a signal before the first trial stops it with nothing lost
        for spec in pending:
            spec["frame_sink"] = ev.video_of(spec["object"], spec["trial"])
        if ev.batch_rows > 1:
            ev.envs += [make_eval_env(task, ev.source_cfg, ev.eval_cfg)
                        for _ in range(min(ev.batch_rows, max(1, len(todo))) - 1)]
            # every call padded to batch_rows: a trial's result does not depend on its batch-mates,
            # so a resumed evaluation (fewer trials left) equals an uninterrupted one
            run_lockstep(ev.envs, policy, pending, ev.make_executor, ev.max_steps, ev.stall_steps,
                         on_done=finished, stage_order=task.stages, batch_rows=ev.batch_rows,
                         oracle_inputs=ev.oracle_inputs)
        else:
            for k, spec in enumerate(pending):
                if trial_runner is not None:  # eval.via_server: the trial runs behind a policy server
                    outcome = trial_runner(env, policy, ev.make_executor(), spec["object"], spec["seed"],
                                           ev.max_steps, ev.stall_steps, frame_sink=spec["frame_sink"],
                                           stage_order=task.stages)
                else:
                    outcome = run_trial(env, policy, ev.make_executor(), spec["object"], spec["seed"],
                                        ev.max_steps, ev.stall_steps, frame_sink=spec["frame_sink"],
                                        stage_order=task.stages, oracle_inputs=ev.oracle_inputs)
                finished(k, outcome)
    finally:
        bar.close()
        for spec in pending:  # a trial that never ended (an exception, a preemption)
            sink = spec.pop("frame_sink", None)
            if sink is not None:
                sink.close()


def assemble_results(ev: _Evaluation, wall: float, cpu_seconds: float) -> dict:
    """results.json from every finished trial (object-major, in the evaluation set's order),
    with the timing; written atomically, then the journal is cleared."""
    latencies: list[float] = []
    errored = 0
    results = ev.results
    for name in ev.objects:  # specs are object-major: this object's trials in order
        obj = ev.task.objects[name]
        entry = {"object": name, "trained": obj.trained, "label": obj.label, "trials": []}
        for index in (i for i, spec in enumerate(ev.specs) if spec["object"] == name):
            latencies.extend(ev.entries[index]["inference_ms"])
            errored += "error" in ev.entries[index]["record"]
            entry["trials"].append(ev.entries[index]["record"])
        results["objects"].append(entry)
    n_trials = len(ev.specs)
    # trials a sim step ended with an exception (each trial's "error" says which): they count as
    # failed at the stage reached, and the table names them
    results["errored_trials"] = errored
    if errored:
        log.warning("Evaluation: %d of %d trials ended by an exception in a sim step (see 'error' "
                    "in %s)", errored, n_trials, ev.out_dir / "results.json")
    lat = np.asarray(latencies) if latencies else np.zeros(1)
    results["timing"] = {
        "wall_seconds": round(wall, 2),
        # this process's CPU for the evaluation (trials reused from a journal cost nothing here)
        "cpu_seconds": round(cpu_seconds, 2),
        "trials_resumed": len(ev.finished),
        "rollouts_per_minute": round(60.0 * n_trials / wall, 2) if wall > 0 else None,
        "inference_ms_mean": round(float(lat.mean()), 3),
        "inference_ms_p95": round(float(np.percentile(lat, 95)), 3),
        "camera_period_ms": round(1e3 / ev.camera_hz, 3),
        # lock-step envs: with N > 1 one batched policy call answers N trials, and each trial's
        # inference time is that whole call
        "envs": ev.batch_rows,
    }
    write_results(results, ev.out_dir / "results.json")
    if ev.journal is not None:
        ev.journal.clear()  # results.json holds every trial now
    log.info("Evaluation: %d trials in %.1f s (%.1f rollouts/min), inference %.2f ms/step mean",
             n_trials, wall, results["timing"]["rollouts_per_minute"] or 0, lat.mean())
    return results


def run_evaluation(policy, source_cfg: DictConfig, eval_cfg: DictConfig, out_dir: str | Path,
                   method: str, seed: int, checkpoint: str = "the policy", task: Task | None = None,
                   weights_id: str | None = None, trial_runner=None) -> dict:
    """:func:`evaluate_policy` for an ``eval_cfg`` already checked: set up, run the trials,
    assemble the results. ``weights_id`` (the checkpoint's SHA-256) names the weights: with it,
    each finished trial is journaled as it ends and a rerun rolls out only the trials the journal
    lacks; without it every trial runs. ``trial_runner`` (default :func:`run_trial`, same
    arguments) runs one trial: ``eval.via_server`` passes its own."""
    clock = CostClock().start()
    task = task or default_task()
    ev = set_up_evaluation(policy, source_cfg, eval_cfg, out_dir, method, seed, checkpoint, task, weights_id)
    t0 = time.perf_counter()
    try:
        run_trials(ev, trial_runner)
    finally:
        for env in ev.envs:
            env.close()
    return assemble_results(ev, time.perf_counter() - t0, clock.cpu_seconds())


def _reached(stages: dict) -> str:
    done = [s for s, ok in stages.items() if ok]
    return done[-1] if done else "none"
