"""CPU time of this process tree, the unit a job's cost is reported in.

``resource.getrusage`` is the kernel's own account (user + system, of this process and of the
children it has waited for: recording workers, DataLoader workers), so a job's cost is read from
its own files instead of being estimated from wall time and a thread count.
"""

from __future__ import annotations

import resource
import time
from dataclasses import dataclass


def process_tree_cpu_seconds() -> float:
    """User + system CPU seconds of this process and its waited-for children so far."""
    own = resource.getrusage(resource.RUSAGE_SELF)
    kids = resource.getrusage(resource.RUSAGE_CHILDREN)
    return own.ru_utime + own.ru_stime + kids.ru_utime + kids.ru_stime


@dataclass
class CostClock:
    """CPU and wall seconds since :meth:`start` (plus ``prior_*``: what earlier attempts of the
    same job spent, carried in a checkpoint so a resumed job's record covers the whole job)."""

    prior_cpu_seconds: float = 0.0
    prior_wall_seconds: float = 0.0

    def start(self) -> CostClock:
        self._cpu0 = process_tree_cpu_seconds()
        self._wall0 = time.perf_counter()
        return self

    def cpu_seconds(self) -> float:
        return self.prior_cpu_seconds + process_tree_cpu_seconds() - self._cpu0

    def wall_seconds(self) -> float:
        return self.prior_wall_seconds + time.perf_counter() - self._wall0

    def as_json(self) -> dict:
        return {"cpu_seconds": round(self.cpu_seconds(), 2), "wall_seconds": round(self.wall_seconds(), 2)}
