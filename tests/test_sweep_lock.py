"""Two multiruns on one sweep dir: the second refuses (or waits), naming the first; a holder
killed by SIGKILL leaves no stale lock."""

import os
import signal
import subprocess
import sys
import time

import pytest
from omegaconf import OmegaConf

from dabi_exp.run.sweep_lock import BUSY_EXIT, SweepBusy, SweepLockCallback, acquire

HOLD = "import sys, time; from dabi_exp.run.sweep_lock import acquire; f = acquire(sys.argv[1]); print('held', flush=True); time.sleep(600)"


def _holder(sweep):
    proc = subprocess.Popen([sys.executable, "-c", HOLD, str(sweep)], stdout=subprocess.PIPE, text=True,
                            env={**os.environ, "OMP_NUM_THREADS": "1"})
    assert proc.stdout.readline().strip() == "held"
    return proc


def test_a_second_multirun_on_a_busy_sweep_dir_refuses_naming_the_first(tmp_path, capsys):
    sweep = tmp_path / "sweep"
    proc = _holder(sweep)
    try:
        with pytest.raises(SweepBusy, match=rf"{sweep} is in use by another multirun \(pid {proc.pid} on "):
            acquire(sweep)
        t0 = time.monotonic()
        with pytest.raises(SweepBusy):
            acquire(sweep, wait_s=0.5)  # waits, then gives up
        assert time.monotonic() - t0 >= 0.5
        cb = SweepLockCallback()
        with pytest.raises(SystemExit) as exit_info:  # what Hydra does not swallow
            cb.on_multirun_start(OmegaConf.create({"hydra": {"sweep": {"dir": str(sweep)}}}))
        assert exit_info.value.code == BUSY_EXIT
        assert "hydra.sweep.dir" in capsys.readouterr().err
    finally:
        proc.send_signal(signal.SIGKILL)  # dies without cleanup
        proc.wait()
    lock = acquire(sweep)  # the kernel released it: no stale lock
    lock.close()
