"""The whole job (train -> evaluate) SIGKILLed at random points, rerun each time with the same
command, ends with the uninterrupted job's metrics.csv and results.json (wall-clock fields and
paths aside): kills land inside training and inside evaluation. Real table2_smoke runs; slow."""

import json
import os
import random
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from dabi_exp.formats.results import without_wall_clock

pytestmark = pytest.mark.slow
REPO = Path(__file__).resolve().parents[1]
ARGS = ["experiment=table2_smoke", "augment=dabi", "threads=1", "trainer.max_steps=60",
        "trainer.checkpoint_every_n_steps=7", "trainer.val_check_interval=20", "trainer.enable_progress_bar=false",
        "eval.objects=[foam_ball,bottle_cap]", "eval.trials=4", "eval.max_seconds=1"]
N_TRIALS = 2 * 4  # eval.objects x eval.trials


def _cmd(run, envs):
    return [sys.executable, "-m", "dabi_exp.train", *ARGS, f"eval.envs={envs}", f"hydra.run.dir={run}"]


def _rows(run: Path) -> int:
    try:
        return max(0, len((run / "metrics.csv").read_text().splitlines()) - 1)
    except OSError:
        return 0


def _trials(run: Path) -> int:
    return len(list((run / "eval" / "trials").glob("0*.json")))


def _kill_when(cmd, env, ready, rng, timeout=1800) -> bool:
    """Start ``cmd``, SIGKILL it a random moment after ``ready()`` holds; True if it was still running."""
    proc = subprocess.Popen(cmd, cwd=REPO, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    t0 = time.monotonic()
    while proc.poll() is None and not ready() and time.monotonic() - t0 < timeout:
        time.sleep(0.05)
    time.sleep(rng.uniform(0, 0.5))
    alive = proc.poll() is None
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    return alive


@pytest.mark.parametrize("envs", [1, 4])  # 4: lock-step, 8 trials on 4 envs, padded calls
def test_a_job_killed_in_training_and_in_evaluation_ends_as_if_never_interrupted(tmp_path, envs):
    seed = random.SystemRandom().randrange(1 << 30)
    rng = random.Random(seed)
    env = {**os.environ, "DABI_CACHE": str(tmp_path / "cache"), "OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}
    ref = tmp_path / "ref"
    done = subprocess.run(_cmd(ref, envs), cwd=REPO, env=env, capture_output=True, text=True, timeout=3600)
    assert done.returncode == 0, done.stderr[-3000:]
    total_rows = _rows(ref)
    run = tmp_path / "killed"
    landed = []
    for _ in range(3):  # inside training: after a random number of metrics rows
        r = rng.randint(1, total_rows - 1)
        landed.append(("train", r, _kill_when(_cmd(run, envs), env, lambda r=r: _rows(run) >= r, rng)))
    for _ in range(3):  # inside evaluation: after a random number of finished trials
        # after k finished trials at least envs + 1 are left, a whole lock-step batch and more:
        # the kill then lands inside the evaluation, never after its results are written
        k = rng.randint(0, N_TRIALS - envs - 1)
        landed.append(("eval", k, _kill_when(_cmd(run, envs), env, lambda k=k: (run / "eval" / "trials").is_dir()
                                              and _trials(run) >= k, rng)))
    assert sum(alive for *_, alive in landed) >= 5, f"envs {envs}, kill seed {seed}: {landed}"
    done = subprocess.run(_cmd(run, envs), cwd=REPO, env=env, capture_output=True, text=True, timeout=3600)
    assert done.returncode == 0, done.stderr[-3000:]
    where = f"envs {envs}, kill seed {seed}: {landed}"
    assert (run / "metrics.csv").read_text() == (ref / "metrics.csv").read_text(), where
    got = json.loads((run / "eval" / "results.json").read_text())
    want = json.loads((ref / "eval" / "results.json").read_text())
    assert without_wall_clock(got) == without_wall_clock(want), where
    assert not (run / "eval" / "trials").exists()
