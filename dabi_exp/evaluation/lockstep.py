"""Lock-step evaluation (``eval.envs`` = N > 1): N sim envs, one trial each at a time, stepped
together with ONE batched policy call per camera step instead of N batch-1 calls.

A batch-1 forward of a small Bi-ACT is mostly per-op overhead, so a batch of 8 costs about as much
as 2 single calls (``benchmarks/study_profile.py`` prints the eval sections). Each env is
independent and deterministic (a trial's world is rebuilt from its seed), so a trial's outcome
depends only on its own observations and the policy's answers: with a policy whose batched rows
equal its single answers, results are identical to sequential evaluation, trial for trial. A
neural policy's batched matmuls may round differently (~1e-6), which can move a trajectory
slightly; that is why ``eval.envs`` defaults to 1.

``batch_rows`` pads every batched call to that many rows (copies of the first running trial's
input, their answers dropped). On CPU at a fixed thread count a row's answer then depends on its
own input only, not on which trials share the call nor on its position (checked bit for bit by
``tests/test_eval_resume_lockstep.py``), so a trial's trajectory does not depend on the schedule:
an evaluation resumed with fewer trials left equals an uninterrupted one, trial for trial.
"""

from __future__ import annotations

import time
from collections import deque
from collections.abc import Callable, Sequence

import numpy as np

from dabi_exp.evaluation.rollout import TrialOutcome, TrialRun


def run_lockstep(envs: Sequence, policy, trials: Sequence[dict], make_ensembler: Callable[[], object],
                 max_steps: int, stall_steps: int | None = None,
                 on_done: Callable[[int, TrialOutcome], None] | None = None,
                 stage_order: Sequence[str] | None = None, batch_rows: int | None = None,
                 oracle_inputs: Sequence[str] = ()) -> list[TrialOutcome]:
    """Run ``trials`` (dicts with ``object``, ``seed`` and optional ``frame_sink``) on ``envs``,
    each env taking the next waiting trial when its current one ends; returns the outcomes in the
    order of ``trials``. ``policy.predict_batch(images [B, n, 3, H, W], states [B, 15])`` answers
    every running trial at once; ``on_done(index, outcome)`` is called as trials finish.
    ``batch_rows`` (>= len(envs)): pad each call to this many rows, see the module docstring.
    ``oracle_inputs`` (``model.oracle_inputs``): each row's trial's true values go along as
    ``predict_batch(..., oracles=[B, L])``, padded like the rest."""
    if not envs:
        raise ValueError("run_lockstep needs at least one env")
    if batch_rows is not None and batch_rows < len(envs):
        raise ValueError(f"batch_rows ({batch_rows}) must be at least the number of envs ({len(envs)})")
    waiting = deque(enumerate(trials))
    slots: list[tuple[int, TrialRun] | None] = [None] * len(envs)
    outcomes: list[TrialOutcome | None] = [None] * len(trials)

    def finish(slot: int) -> None:
        index, run = slots[slot]
        outcomes[index] = run.outcome()
        slots[slot] = None
        if on_done is not None:
            on_done(index, outcomes[index])

    while True:
        for slot, env in enumerate(envs):
            while slots[slot] is None and waiting:
                index, spec = waiting.popleft()
                run = TrialRun(env, make_ensembler(), spec["object"], spec["seed"], max_steps, stall_steps,
                               frame_sink=spec.get("frame_sink"), oracle_inputs=oracle_inputs,
                               **({"stage_order": stage_order} if stage_order else {}))
                run.start()
                slots[slot] = (index, run)
                if run.done:  # max_steps < 1
                    finish(slot)
        active = [slot for slot, entry in enumerate(slots) if entry is not None]
        if not active:
            break
        queries = [slots[slot][1].query(policy.camera_names) for slot in active]
        # chunk execution: only the trials whose chunk has run out are asked (all of them, always,
        # under ensembling); the others go on with the chunk they hold
        asking = [i for i, slot in enumerate(active) if slots[slot][1].wants_chunk()]
        chunks: list = [None] * len(active)
        call = None
        if asking:
            t0 = time.perf_counter()
            images = np.stack([queries[i][0] for i in asking])
            states = np.stack([queries[i][1] for i in asking])
            oracles = np.stack([slots[active[i]][1].oracle for i in asking]) if oracle_inputs else None
            pad = (batch_rows or 0) - len(asking)
            if pad > 0:  # the same call shape every step, whatever is still running
                images = np.concatenate([images, np.repeat(images[:1], pad, axis=0)])
                states = np.concatenate([states, np.repeat(states[:1], pad, axis=0)])
                if oracles is not None:
                    oracles = np.concatenate([oracles, np.repeat(oracles[:1], pad, axis=0)])
            answers = (policy.predict_batch(images, states) if oracles is None
                       else policy.predict_batch(images, states, oracles=oracles))[: len(asking)]
            call = time.perf_counter() - t0  # every asking trial waited for the whole batched call
            for i, answer in zip(asking, answers):
                chunks[i] = answer
        for slot, chunk in zip(active, chunks):
            slots[slot][1].advance(chunk, call)
            if slots[slot][1].done:
                finish(slot)
    return outcomes  # type: ignore[return-value]
