"""One evaluation trial: the policy, queried at camera rate, drives the sim follower.

The policy's (temporally ensembled) prediction is the leader reference of the follower's
bilateral controller, as in Bi-ACT: a reference, not a motor command. A policy that outputs
NaN/inf or commands angles outside the joint limits ends its trial as failed at the stage
reached, with the reason recorded. An exception inside a sim step does the same and marks the
trial ``error`` (counted in results.json and named under the table). Any other exception -- from
the policy, the ensembler or ``env.reset`` -- is a bug or a mismatched checkpoint/config, never a
trial outcome: it propagates and fails the job, so it cannot show up as a 0 % success rate.
"""

from __future__ import annotations

import logging
import time
from dataclasses import dataclass, field

import numpy as np

from dabi_exp.formats.results import STAGES, make_cumulative
from dabi_exp.util.numbers import flat_numbers

log = logging.getLogger(__name__)

# Reference angles may overshoot the joint limits by this much (rad) before the trial is ended:
# an ensembled reference near a limit is normal, one far past it is a diverged policy.
LIMIT_MARGIN = 0.1


@dataclass
class TrialOutcome:
    seed: int
    stages: dict[str, bool]
    reason: str
    steps: int
    sim_seconds: float
    inference_ms: list[float] = field(default_factory=list)
    wall_seconds: float = 0.0
    error: str | None = None  # "<ExceptionType>: message" when a sim step raised
    # sim seconds at which each stage was first reached (None: never); how long a trial may go
    # without progress (eval.stall_seconds) is calibrated from these
    stage_seconds: dict[str, float | None] | None = None
    # where and why the trial was lost (the env's trial_diagnostics(), e.g. Put-in-Drawer's grasp
    # and handle errors), and how much the executed chunks disagreed (the executor's stats())
    miss_log: dict | None = None
    chunks: dict | None = None

    def as_json(self) -> dict:
        ms = np.asarray(self.inference_ms) if self.inference_ms else np.zeros(1)
        out = {"seed": self.seed, "stages": self.stages, "reason": self.reason, "steps": self.steps,
               "sim_seconds": round(self.sim_seconds, 3), "wall_seconds": round(self.wall_seconds, 3),
               "inference_ms_mean": round(float(ms.mean()), 3)}
        if self.stage_seconds is not None:
            out["stage_seconds"] = self.stage_seconds
        if self.error is not None:
            out["error"] = self.error
        if self.miss_log is not None:
            out["miss_log"] = self.miss_log
        if self.chunks:
            out["chunks"] = self.chunks
        return out


def oracle_values(env, keys) -> np.ndarray | None:
    """The trial's true values of ``keys`` (``model.oracle_inputs``) as float32[L], read from the
    env's scene after its reset (``env.placement_record()``: for the sim, the placement in the
    world frame and units a demo's meta.yaml records); None when ``keys`` is empty. ValueError
    naming model.oracle_inputs for an env that cannot say them."""
    keys = list(keys or ())
    if not keys:
        return None
    record = getattr(env, "placement_record", None)
    if not callable(record):
        raise ValueError(f"model.oracle_inputs={keys}: the {type(env).__name__} env records no placement "
                         "(no placement_record()), so the evaluation cannot supply the true values; the "
                         "oracle state is a sim-only diagnostic")
    placement = record() or {}
    values: list[float] = []
    for key in keys:
        if key not in placement:
            raise ValueError(f"model.oracle_inputs: the evaluation cannot supply {key!r}: a trial's scene "
                             f"records {sorted(placement)}")
        try:
            values += flat_numbers(placement[key])
        except ValueError as e:
            raise ValueError(f"model.oracle_inputs: {key!r} must be a number or a list of numbers, "
                             f"got {placement[key]!r} ({e})") from None
    return np.asarray(values, dtype=np.float32)


def call_policy(policy, images, state, oracle):
    """``policy(images, state)``, with ``oracle=`` only when the trial has oracle inputs (so a
    policy without the option is called exactly as before)."""
    return policy(images, state) if oracle is None else policy(images, state, oracle=oracle)


def observation_images(obs, camera_names) -> np.ndarray:
    """uint8 [n_cams, 3, H, W] in the policy's camera order (a blind policy, no cameras: empty)."""
    if not camera_names:
        return np.zeros((0, 3, 0, 0), np.uint8)
    return np.stack([obs.images[n] for n in camera_names]).transpose(0, 3, 1, 2)


class TrialRun:
    """One trial, stepped from outside: ``start()``, then while not ``done``: ``query()`` -> the
    policy's chunk -> ``advance(chunk, call_seconds)``; ``outcome()`` at the end. :func:`run_trial`
    drives one; lock-step evaluation (``eval.envs``) drives several with one batched policy call.
    ``ensembler`` None queries the chunk's first action only; an executor that does not want a
    chunk at every step (``wants_chunk()`` False, chunk execution) gets ``advance(None, None)``.
    ``oracle_inputs`` (``model.oracle_inputs``): after the reset, ``oracle`` holds the trial's
    true values of those keys, read from its scene (None without them)."""

    def __init__(self, env, ensembler, object_name: str, seed: int, max_steps: int,
                 stall_steps: int | None = None, frame_sink=None, stage_order=STAGES,
                 oracle_inputs=()) -> None:
        self.env, self.ensembler, self.object_name, self.seed = env, ensembler, object_name, int(seed)
        self.oracle_inputs = tuple(oracle_inputs or ())
        self.oracle: np.ndarray | None = None
        self.stage_order = tuple(stage_order)  # the task's stages; the trial ends at the last
        self.max_steps, self.stall_steps, self.frame_sink = int(max_steps), stall_steps, frame_sink
        self.done = False

    def start(self) -> None:
        self.t_start = time.perf_counter()
        self.stages = {s: False for s in self.stage_order}
        self.stage_seconds: dict[str, float | None] = {s: None for s in self.stage_order}
        self.inference_ms: list[float] = []
        self.steps, self.reason, self.sim_t, self.error = 0, "time limit", 0.0, None
        self.lower, self.upper = (np.asarray(a, dtype=np.float64) for a in self.env.joint_limits)
        self.obs = self.env.reset(self.object_name, self.seed)
        self.oracle = oracle_values(self.env, self.oracle_inputs)  # this trial's scene, as reset
        if self.ensembler is not None:
            self.ensembler.reset()
        self.last_progress = 0
        self.done = self.max_steps < 1

    def query(self, camera_names) -> tuple[np.ndarray, np.ndarray]:
        """The policy's input for this step: uint8 [n_cams, 3, H, W] and the state."""
        if self.frame_sink is not None:
            self.frame_sink(self.obs)
        return observation_images(self.obs, camera_names), self.obs.state

    def wants_chunk(self) -> bool:
        """Whether this step needs a policy call (always, unless chunk execution is mid-chunk)."""
        return self.ensembler is None or self.ensembler.wants_chunk()

    def advance(self, chunk, call_seconds: float | None) -> None:
        """Apply the chunk the policy returned for :meth:`query` (None: the executor's current
        chunk goes on); ``call_seconds`` is how long that call took (the step's inference time is
        the call plus ensembling; steps without a call record none)."""
        self.steps += 1
        steps = self.steps
        t0 = time.perf_counter()
        action = self.ensembler.update(chunk) if self.ensembler is not None else np.asarray(chunk)[0]
        if chunk is not None:
            self.inference_ms.append(1e3 * (call_seconds + time.perf_counter() - t0))
        lower, upper = self.lower, self.upper
        if not np.all(np.isfinite(action)):
            self._end("policy output NaN/inf")
            return
        angles = np.asarray(action[: len(lower)], dtype=np.float64)
        if np.any(angles < lower - LIMIT_MARGIN) or np.any(angles > upper + LIMIT_MARGIN):
            bad = int(np.argmax((angles < lower - LIMIT_MARGIN) | (angles > upper + LIMIT_MARGIN)))
            self._end(f"reference leaves joint limits (joint {bad}: {angles[bad]:.3f} rad)")
            return
        try:
            self.obs, flags = self.env.step(np.asarray(action, dtype=np.float32))
        except Exception as e:  # noqa: BLE001 - a broken sim step fails this trial, never the run
            log.warning("trial %s seed %d: sim step %d failed: %r", self.object_name, self.seed, steps, e)
            self.error = f"{type(e).__name__}: {e}"
            self._end(f"error: {self.error}")
            return
        self.sim_t = float(self.obs.t)
        new = make_cumulative(flags, self.stage_order)
        if sum(new.values()) > sum(self.stages.values()):
            self.last_progress = steps
            for s in self.stage_order:
                if new[s] and self.stage_seconds[s] is None:
                    self.stage_seconds[s] = round(self.sim_t, 3)
        self.stages = new
        if self.stages[self.stage_order[-1]]:
            self._end("completed")
        elif self.stall_steps and steps - self.last_progress >= self.stall_steps:
            self._end(f"no stage progress for {self.stall_steps} steps")
        elif steps >= self.max_steps:
            self._end("time limit")

    def _end(self, reason: str) -> None:
        self.reason, self.done = reason, True

    def outcome(self) -> TrialOutcome:
        stages = make_cumulative(self.stages, self.stage_order)
        diagnose = getattr(self.env, "trial_diagnostics", None)  # an optional TaskEnv hook
        stats = getattr(self.ensembler, "stats", None)
        return TrialOutcome(seed=self.seed, stages=stages, reason=self.reason,
                            steps=self.steps, sim_seconds=self.sim_t, inference_ms=self.inference_ms,
                            wall_seconds=time.perf_counter() - self.t_start, error=self.error,
                            stage_seconds=dict(self.stage_seconds),
                            miss_log=diagnose(stages) if callable(diagnose) else None,
                            chunks=stats() if callable(stats) else None)


def run_trial(env, policy, ensembler, object_name: str, seed: int, max_steps: int,
              stall_steps: int | None = None, frame_sink=None, stage_order=STAGES,
              oracle_inputs=()) -> TrialOutcome:
    """Roll out one trial; ``ensembler`` None queries the chunk's first action only;
    ``oracle_inputs``: the keys whose true values the policy is given (``oracle=``)."""
    run = TrialRun(env, ensembler, object_name, seed, max_steps, stall_steps, frame_sink, stage_order,
                   oracle_inputs=oracle_inputs)
    run.start()
    while not run.done:
        images, state = run.query(policy.camera_names)
        if not run.wants_chunk():
            run.advance(None, None)
            continue
        t0 = time.perf_counter()
        chunk = call_policy(policy, images, state, run.oracle)
        run.advance(chunk, time.perf_counter() - t0)
    return run.outcome()
