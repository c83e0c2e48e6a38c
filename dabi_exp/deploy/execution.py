"""How the policy's chunks become one leader command per camera period, per trial: the same rule
the sim rollouts use (``dabi_exp.evaluation.rollout.TrialRun`` with the evaluator's executor),
built from the same ``eval`` keys, so a served policy and an in-process rollout turn equal chunks
into equal commands, bit for bit.

- ``eval.temporal_ensemble: true``: ACT's temporal ensembling (``TemporalEnsembler``, weights
  ``exp(-eval.ensemble_m * i)``, oldest first; over the newest ``eval.ensemble_last`` chunks where
  the installed code has that key);
- ``false``: the chunk's first action, or (``eval.execute_k``, where the installed code has chunk
  execution) ``k`` actions of each chunk open loop, the policy asked again every ``k`` periods.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from dabi_exp.policy import inference


def _optional_int(value, key: str) -> int | None:
    if value is None:
        return None
    if isinstance(value, bool) or not float(value).is_integer() or int(value) < 1:
        raise ValueError(f"{key} must be null or an integer >= 1, got {value!r}")
    return int(value)


@dataclass(frozen=True)
class ExecutionSettings:
    temporal_ensemble: bool
    ensemble_m: float
    ensemble_last: int | None = None
    execute_k: int | None = None

    @classmethod
    def from_eval_cfg(cls, eval_cfg) -> ExecutionSettings:
        m = float(eval_cfg.get("ensemble_m", 0.01))
        if not np.isfinite(m) or abs(m) > 1:
            raise ValueError(f"eval.ensemble_m must be a number in [-1, 1], got {m}")
        s = cls(bool(eval_cfg.get("temporal_ensemble", True)), m,
                _optional_int(eval_cfg.get("ensemble_last"), "eval.ensemble_last"),
                _optional_int(eval_cfg.get("execute_k"), "eval.execute_k"))
        if s.execute_k is not None and s.temporal_ensemble:
            raise ValueError("eval.execute_k (execute k actions of each chunk open loop) needs "
                             "eval.temporal_ensemble=false")
        if s.ensemble_last is not None and not s.temporal_ensemble:
            raise ValueError("eval.ensemble_last (ensemble the newest N chunks) needs eval.temporal_ensemble=true")
        return s

    def as_json(self) -> dict:
        out = {"temporal_ensemble": self.temporal_ensemble, "ensemble_m": self.ensemble_m}
        if self.ensemble_last is not None:
            out["ensemble_last"] = self.ensemble_last
        if self.execute_k is not None:
            out["execute_k"] = self.execute_k
        return out

    def overrides(self) -> list[str]:
        """Command-line overrides that give a server these settings."""
        out = [f"eval.temporal_ensemble={str(self.temporal_ensemble).lower()}", f"eval.ensemble_m={self.ensemble_m!r}"]
        out += [f"++eval.{k}={v}" for k, v in (("ensemble_last", self.ensemble_last), ("execute_k", self.execute_k))
                if v is not None]
        return out

    def executor(self, chunk_size: int):
        """The per-trial executor the in-process evaluation would build (None: first action)."""
        if self.temporal_ensemble:
            if self.ensemble_last is None:
                return inference.TemporalEnsembler(chunk_size, m=self.ensemble_m)
            try:
                return inference.TemporalEnsembler(chunk_size, m=self.ensemble_m, last=self.ensemble_last)
            except TypeError:
                raise ValueError("eval.ensemble_last: this installation's TemporalEnsembler has no "
                                 "`last`") from None
        if self.execute_k is not None:
            executor = getattr(inference, "ChunkExecutor", None)
            if executor is None:
                raise ValueError("eval.execute_k: this installation has no chunk execution (ChunkExecutor)")
            return executor(chunk_size, self.execute_k)
        return None


class CommandStream:
    """One trial's commands: per camera period, ``wants_chunk()`` says whether the policy must be
    asked, then ``command(chunk or None)``; ``reset()`` between trials (and after a gap in the
    robot's stream, so no stale chunk is averaged into the first command)."""

    def __init__(self, settings: ExecutionSettings, chunk_size: int) -> None:
        self.settings = settings
        self.ensembler = settings.executor(chunk_size)

    def reset(self) -> None:
        if self.ensembler is not None:
            self.ensembler.reset()

    def wants_chunk(self) -> bool:
        wants = getattr(self.ensembler, "wants_chunk", None)
        return True if wants is None else bool(wants())

    def stats(self) -> dict | None:
        """How much this trial's overlapping chunks disagreed (the executor's stats, as the
        in-process rollout records them per trial); None for first-action execution."""
        stats = getattr(self.ensembler, "stats", None)
        return stats() if callable(stats) else None

    def command(self, chunk: np.ndarray | None) -> np.ndarray:
        # exactly TrialRun.advance's arithmetic: a float32 [15] either way
        if self.ensembler is not None:
            return self.ensembler.update(chunk)
        return np.asarray(chunk)[0]
