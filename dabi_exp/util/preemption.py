"""Preemption: on SIGTERM, SIGUSR1 or SIGUSR2 a job checkpoints within a bounded time and exits
with :data:`REQUEUE_EXIT`, the status the launchers treat as "requeue, then resume".

Slurm sends SIGTERM when it preempts a job, and the ``--signal`` of the job (``signal_delay_s``
seconds before the time limit) as SIGUSR2 under submitit (its default, ``SUBMITIT_PREEMPT_SIGNAL``)
or SIGUSR1 as Lightning's own Slurm requeue expects; all three mean the same here. The handler
only records the request; the work stops at the next clean point:

- training: at the end of the running optimizer step (plus the validation running then, if any)
  ``last.ckpt`` is written and :class:`Preempted` is raised (``exact_resume.CadenceCheckpoint``);
- evaluation: before the next trial (finished trials are journaled as they end).

So the bound is one training step + one validation + one checkpoint write, or one trial.
"""

from __future__ import annotations

import logging
import signal
import threading

log = logging.getLogger(__name__)

REQUEUE_EXIT = 75  # EX_TEMPFAIL: "try again later"
SIGNALS = (signal.SIGTERM, signal.SIGUSR1, signal.SIGUSR2)


class Preempted(Exception):
    """A preemption signal arrived; the job's state is on disk and it exits for requeue."""


_received: list[int] = []


def _handler(signum, frame) -> None:
    if not _received:
        log.warning("Received %s: checkpointing at the next clean point, then exiting for requeue "
                    "(status %d)", signal.Signals(signum).name, REQUEUE_EXIT)
    _received.append(signum)


def install() -> None:
    """Record SIGTERM/SIGUSR1/SIGUSR2 instead of dying of them (main thread only; elsewhere a no-op).
    Called at a job's start and again when training starts (Lightning installs its own SIGTERM
    handler in fit, whose exception would stop training at points a resume can't continue from)."""
    if threading.current_thread() is not threading.main_thread():
        return
    for sig in SIGNALS:
        signal.signal(sig, _handler)


def requested() -> str | None:
    """The name of the first preemption signal received, or None."""
    return signal.Signals(_received[0]).name if _received else None


def reset() -> None:
    _received.clear()


def check(where: str) -> None:
    """Raise :class:`Preempted` if a preemption signal arrived; ``where`` says what is on disk."""
    name = requested()
    if name:
        raise Preempted(f"preempted by {name}: {where}; exiting with status {REQUEUE_EXIT} for requeue "
                        "(rerun the same command to resume)")
