"""Hydra callback that writes Table II into the sweep dir.

Register it in ``conf/config.yaml``::

    hydra:
      callbacks:
        table2:
          _target_: dabi_exp.report.callback.Table2Callback

``on_multirun_end`` aggregates ``hydra.sweep.dir`` and writes table2.{md,csv,tex,png} there.
Hydra's BasicSweeper raises as soon as it sees a failed job's result, *before* calling
``on_multirun_end``, so a sweep with one failed job would get no table at all. Therefore the
callback also refreshes the sweep's tables in ``on_job_end`` of every multirun job (cheap, atomic
writes; the last job to finish leaves the complete table). Set ``after_each_job: false`` to only
write at the end. Neither hook ever raises: problems are logged.
"""

from __future__ import annotations

import contextlib
import logging
from pathlib import Path
from typing import Any

from hydra.experimental.callback import Callback
from omegaconf import DictConfig, OmegaConf

log = logging.getLogger(__name__)


@contextlib.contextmanager
def _sweep_lock(sweep_dir: Path):
    """Serialise table writers of one sweep (parallel jobs ending together), so the writer that
    aggregates last also writes last. Best effort: no lock where fcntl is unavailable."""
    try:
        import fcntl
    except ImportError:  # pragma: no cover - Windows
        yield
        return
    with open(sweep_dir / ".table2.lock", "a") as f:
        try:
            fcntl.flock(f, fcntl.LOCK_EX)
        except OSError:  # e.g. a file system without locks
            pass
        try:
            yield
        finally:
            with contextlib.suppress(OSError):
                fcntl.flock(f, fcntl.LOCK_UN)


def write_sweep_tables(sweep_dir, quiet: bool = False) -> dict[str, Path] | None:
    """Aggregate ``sweep_dir`` and write its tables there; returns the paths (None on failure).
    Never raises."""
    try:
        from dabi_exp.report.aggregate import collect
        from dabi_exp.report.render import format_markdown, write_tables

        sweep_dir = Path(sweep_dir)
        if not sweep_dir.is_dir():
            log.warning("Table II: sweep dir %s does not exist; no table written", sweep_dir)
            return None
        with _sweep_lock(sweep_dir):
            collection = collect([sweep_dir], relative_to=sweep_dir)
            paths = write_tables(collection, sweep_dir)
        if not quiet:
            log.info("Table II for %s:\n%s", sweep_dir, format_markdown(collection))
        for problem in collection.problems:
            (log.debug if quiet else log.warning)("Table II: %s", problem)
        if collection.empty:
            (log.debug if quiet else log.warning)(
                "Table II: no job in %s produced valid results", sweep_dir
            )
        else:
            (log.debug if quiet else log.info)(
                "Table II: wrote %s", ", ".join(str(p) for p in paths.values())
            )
        return paths
    except Exception:  # a report must never break the sweep
        log.exception("Table II: could not write the tables for %s", sweep_dir)
        return None


class Table2Callback(Callback):
    def __init__(self, after_each_job: bool = True, **_: Any) -> None:
        self.after_each_job = bool(after_each_job)

    @staticmethod
    def _sweep_dir(config: DictConfig) -> str | None:
        try:
            value = OmegaConf.select(config, "hydra.sweep.dir", throw_on_missing=True)
        except Exception:
            log.exception("Table II: cannot resolve hydra.sweep.dir")
            return None
        if value is None:
            log.warning("Table II: config has no hydra.sweep.dir; no table written")
        return None if value is None else str(value)

    def on_multirun_end(self, config: DictConfig, **kwargs: Any) -> None:
        try:
            sweep_dir = self._sweep_dir(config)
            if sweep_dir is not None:
                write_sweep_tables(sweep_dir)
        except Exception:
            log.exception("Table II: on_multirun_end failed")

    def on_job_end(self, config: DictConfig, job_return: Any = None, **kwargs: Any) -> None:
        if not self.after_each_job:
            return
        try:
            mode = OmegaConf.select(config, "hydra.mode")
            if mode is None or str(mode).split(".")[-1] != "MULTIRUN":
                return
            sweep_dir = self._sweep_dir(config)
            if sweep_dir is not None:
                write_sweep_tables(sweep_dir, quiet=True)
        except Exception:
            log.exception("Table II: on_job_end failed")
