"""Preemption, locally: SIGUSR1 or SIGTERM to a training job -> last.ckpt written within one step,
exit status REQUEUE_EXIT; the rerun (what a requeue runs) resumes bit-exactly."""

import os
import signal
import subprocess
import sys
import time

import pytest
import torch

from dabi_exp.policy.training import TrainingPlan
from dabi_exp.util.preemption import REQUEUE_EXIT
from dabi_exp.policy import train_policy
from resume_driver import job_cfg, job_data
from test_exact_resume import DRIVER, REPO, assert_same, outcome


def _signalled_run(run, sig, after_rows, timeout=300):
    env = {**os.environ, "OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1",
           "PYTHONPATH": os.pathsep.join([str(REPO), str(DRIVER.parent), os.environ.get("PYTHONPATH", "")])}
    proc = subprocess.Popen([sys.executable, str(DRIVER), str(run), "24", "50", "4"], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, env=env)
    rows, last_step = 0, None
    for line in proc.stdout:
        if line.startswith("step"):
            rows, last_step = rows + 1, int(line.split()[1])
            if rows == after_rows:
                proc.send_signal(sig)
                sent = time.monotonic()
                break
    out, err = proc.communicate(timeout=timeout)
    took = time.monotonic() - sent
    return proc.returncode, out, err, last_step, took


@pytest.mark.slow  # three job processes (~30-40 s on 2 idle cores): over the default suite's budget
def test_a_signal_checkpoints_exits_for_requeue_and_the_rerun_resumes_exactly(tmp_path):
    ref = tmp_path / "ref"
    # checkpoint cadence 50 > max_steps: only the signals (and validations) write last.ckpt
    train_policy(TrainingPlan.from_cfg(job_cfg(24, 50)), job_data(4), ref)
    run = tmp_path / "job"
    for sig, after in ((signal.SIGUSR1, 3), (signal.SIGTERM, 5)):
        code, out, err, step, took = _signalled_run(run, sig, after)
        assert code == REQUEUE_EXIT, (code, err[-3000:])
        assert f"preempted by {sig.name}" in out
        saved = torch.load(run / "checkpoints" / "last.ckpt", weights_only=True)["global_step"]
        assert step is not None and step + 1 <= saved <= step + 3, (step, saved)  # within a step or two
        assert took < 120  # one step + a checkpoint write + exit, on a loaded 2-core box
    env = {**os.environ, "OMP_NUM_THREADS": "1", "PYTHONPATH": os.pathsep.join([str(REPO), str(DRIVER.parent)])}
    done = subprocess.run([sys.executable, str(DRIVER), str(run), "24", "50", "4"], capture_output=True,
                          text=True, env=env, timeout=300)
    assert done.returncode == 0, done.stderr[-3000:]
    assert_same(outcome(run), outcome(ref), "preempted twice, then resumed")
