"""One multirun per sweep dir at a time: a second one on the same ``hydra.sweep.dir`` refuses
(or, with ``wait_s``, waits) instead of interleaving its jobs with the first one's.

A Hydra callback registered in ``conf/config.yaml`` (``hydra.callbacks.sweep_lock``). At
``on_multirun_start`` it takes an exclusive ``flock`` on ``<sweep dir>/.sweep.lock`` and holds it
until the multirun's process exits; the file names the holder (pid, host, command, start time) for
the message the second multirun prints. The kernel drops the lock when the holder dies, even by
SIGKILL, so there is never a stale lock to delete. File systems without ``flock`` (some network
mounts) get a warning and no lock.
"""

from __future__ import annotations

import json
import logging
import os
import socket
import sys
import time
from pathlib import Path
from typing import Any

from hydra.experimental.callback import Callback
from omegaconf import DictConfig

log = logging.getLogger(__name__)
LOCK_NAME = ".sweep.lock"
BUSY_EXIT = 3


class SweepBusy(SystemExit):
    """Another multirun holds the sweep dir (a SystemExit: Hydra swallows a callback's Exception)."""


def _holder(path: Path) -> str:
    try:
        h = json.loads(path.read_text(encoding="utf-8"))
        return (f"pid {h['pid']} on {h['host']}, started {h['started']}: "
                f"{' '.join(h['argv'])[:200]}")
    except (OSError, ValueError, KeyError, TypeError):
        return "an unknown process"


def acquire(sweep_dir: str | Path, wait_s: float = 0.0):
    """An open file holding the sweep dir's lock, or raise :class:`SweepBusy` naming the holder."""
    import fcntl

    sweep_dir = Path(sweep_dir)
    sweep_dir.mkdir(parents=True, exist_ok=True)
    path = sweep_dir / LOCK_NAME
    f = open(path, "a+", encoding="utf-8")  # noqa: SIM115 - held open for the multirun's lifetime
    deadline = time.monotonic() + float(wait_s)
    while True:
        try:
            fcntl.flock(f, fcntl.LOCK_EX | fcntl.LOCK_NB)
            break
        except BlockingIOError:
            if time.monotonic() >= deadline:
                f.close()
                raise SweepBusy(f"{sweep_dir} is in use by another multirun ({_holder(path)}); its jobs "
                                f"would interleave with this one's. Wait for it to end (or set "
                                f"hydra.callbacks.sweep_lock.wait_s=SECONDS to wait), or use another "
                                f"hydra.sweep.dir") from None
            time.sleep(min(5.0, max(0.1, deadline - time.monotonic())))
        except OSError as e:  # no flock on this file system
            log.warning("%s: cannot lock (%s); two multiruns on this sweep dir would not be kept apart", path, e)
            return f
    f.seek(0)
    f.truncate()
    f.write(json.dumps({"pid": os.getpid(), "host": socket.gethostname(), "argv": sys.argv,
                        "started": time.strftime("%Y-%m-%d %H:%M:%S")}) + "\n")
    f.flush()
    return f


class SweepLockCallback(Callback):
    def __init__(self, wait_s: float = 0.0) -> None:
        self.wait_s = float(wait_s)
        self._lock = None

    def on_multirun_start(self, config: DictConfig, **kwargs: Any) -> None:
        try:
            self._lock = acquire(config.hydra.sweep.dir, self.wait_s)
        except SweepBusy as e:
            log.error("%s", e.code)
            print(e.code, file=sys.stderr)
            raise SweepBusy(BUSY_EXIT) from None

    def on_multirun_end(self, config: DictConfig, **kwargs: Any) -> None:
        if self._lock is not None:
            self._lock.close()  # releases the flock
            self._lock = None
