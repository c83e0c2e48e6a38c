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

from dabi_exp.objects import STAGES
from dabi_exp.report.results import make_cumulative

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

    def as_json(self) -> dict:
        ms = np.asarray(self.inference_ms) if self.inference_ms else np.zeros(1)
        out = {"seed": self.seed, "stages": self.stages, "reason": self.reason, "steps": self.steps,
               "sim_seconds": round(self.sim_seconds, 3), "wall_seconds": round(self.wall_seconds, 3),
               "inference_ms_mean": round(float(ms.mean()), 3)}
        if self.error is not None:
            out["error"] = self.error
        return out


def observation_images(obs, camera_names) -> np.ndarray:
    """uint8 [n_cams, 3, H, W] in the policy's camera order."""
    return np.stack([obs.images[n] for n in camera_names]).transpose(0, 3, 1, 2)


def run_trial(env, policy, ensembler, object_name: str, seed: int, max_steps: int,
              stall_steps: int | None = None, frame_sink=None) -> TrialOutcome:
    """Roll out one trial; ``ensembler`` None queries the chunk's first action only."""
    t_start = time.perf_counter()
    stages = {s: False for s in STAGES}
    inference_ms: list[float] = []
    steps, reason, sim_t = 0, "time limit", 0.0
    lower, upper = (np.asarray(a, dtype=np.float64) for a in env.joint_limits)
    error = None
    obs = env.reset(object_name, seed)
    if ensembler is not None:
        ensembler.reset()
    last_progress = 0
    for steps in range(1, max_steps + 1):
        if frame_sink is not None:
            frame_sink(obs)
        t0 = time.perf_counter()
        chunk = policy(observation_images(obs, policy.camera_names), obs.state)
        action = ensembler.update(chunk) if ensembler is not None else np.asarray(chunk)[0]
        inference_ms.append(1e3 * (time.perf_counter() - t0))
        if not np.all(np.isfinite(action)):
            reason = "policy output NaN/inf"
            break
        angles = np.asarray(action[: len(lower)], dtype=np.float64)
        if np.any(angles < lower - LIMIT_MARGIN) or np.any(angles > upper + LIMIT_MARGIN):
            bad = int(np.argmax((angles < lower - LIMIT_MARGIN) | (angles > upper + LIMIT_MARGIN)))
            reason = f"reference leaves joint limits (joint {bad}: {angles[bad]:.3f} rad)"
            break
        try:
            obs, flags = env.step(np.asarray(action, dtype=np.float32))
        except Exception as e:  # noqa: BLE001 - a broken sim step fails this trial, never the run
            log.warning("trial %s seed %d: sim step %d failed: %r", object_name, seed, steps, e)
            error = f"{type(e).__name__}: {e}"
            reason = f"error: {error}"
            break
        sim_t = float(obs.t)
        new = make_cumulative(flags)
        if sum(new.values()) > sum(stages.values()):
            last_progress = steps
        stages = new
        if stages[STAGES[-1]]:
            reason = "completed"
            break
        if stall_steps and steps - last_progress >= stall_steps:
            reason = f"no stage progress for {stall_steps} steps"
            break
    return TrialOutcome(seed=int(seed), stages=make_cumulative(stages), reason=reason, steps=steps,
                        sim_seconds=sim_t, inference_ms=inference_ms,
                        wall_seconds=time.perf_counter() - t_start, error=error)
