"""Bit-exact resume: a training job killed anywhere and rerun with the same command ends with the
numbers of one never interrupted -- every logged loss, the best checkpoint, the final weights.

- resuming from every checkpoint an uninterrupted job published (a copy of the run dir as it was
  on disk right then: the worst moment for a kill) gives the uninterrupted job's files;
- a job SIGKILLed at random points (a random step plus a random fraction of a step, so kills land
  inside checkpoint and metrics writes too) and rerun each time gives them as well.
"""

import os
import random
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
import torch
from resume_driver import job_cfg, job_data

from dabi_exp.policy.training import TrainingPlan
from dabi_exp.formats.results import without_wall_clock
from dabi_exp.policy import checkpoints as ckpt_module
from dabi_exp.policy import train_policy
from dabi_exp.policy.protocol import read_training_record

DRIVER = Path(__file__).with_name("resume_driver.py")
REPO = Path(__file__).resolve().parents[1]


def outcome(run: Path) -> dict:
    """What must not change: every metrics row, the final weights, which checkpoint was best."""
    last = torch.load(run / "checkpoints" / "last.ckpt", map_location="cpu", weights_only=True)
    best = sorted(p.name for p in (run / "checkpoints").glob("best-*.ckpt"))
    ckpts = {p.name for p in (run / "checkpoints").glob("*.ckpt")}
    sides = {p.name[: -len(".sha256")] for p in (run / "checkpoints").glob("*.sha256")}
    assert sides == ckpts, f"{run}: checkpoints and SHA-256 sidecars differ: {sorted(ckpts ^ sides)}"
    record = None  # the record, its checkpoint paths relative to the run (ref and killed runs differ)
    if (run / "training.json").is_file():
        # its cost records (cpu_seconds, wall_seconds) measure the machine, not the training
        record = without_wall_clock(read_training_record(run))
        for kept in record["checkpoints"].values():
            kept["path"] = str(Path(kept["path"]).relative_to(run))
    return {"metrics": (run / "metrics.csv").read_text(), "step": last["global_step"],
            "weights": last["state_dict"], "best": best, "record": record}


def assert_same(got: dict, want: dict, where: str) -> None:
    assert got["step"] == want["step"], where
    assert got["best"] == want["best"], where
    assert got["metrics"] == want["metrics"], f"{where}: metrics.csv differs"
    assert got["record"] == want["record"], f"{where}: training.json differs"
    assert got["weights"].keys() == want["weights"].keys()
    for k, v in want["weights"].items():
        assert torch.equal(got["weights"][k], v), f"{where}: {k} differs"


@pytest.mark.parametrize("n_val", [4, pytest.param(0, marks=pytest.mark.slow)], ids=["with-val", "no-val"])
def test_resume_from_every_published_checkpoint_is_bit_exact(tmp_path, monkeypatch, n_val):
    run, snaps = tmp_path / "run", []
    publish = ckpt_module.publish

    def snapshot(tmp, path):  # the run dir exactly as a kill right after this publish would leave it
        out = publish(tmp, path)
        if Path(path).name == "last.ckpt":
            snaps.append(shutil.copytree(run, tmp_path / f"snap{len(snaps)}"))
        return out

    monkeypatch.setattr(ckpt_module, "publish", snapshot)
    # 5 batches an epoch, last.ckpt every 4 steps and at each validation (every 6): saves at batch
    # ends, at validation ends and across epoch boundaries
    train_policy(TrainingPlan.from_cfg(job_cfg(16, 4)), job_data(n_val), run)
    monkeypatch.setattr(ckpt_module, "publish", publish)
    want = outcome(run)
    steps = [torch.load(s / "checkpoints" / "last.ckpt", weights_only=True)["global_step"] for s in snaps]
    assert {4, 8, 12, 16} <= set(steps) and (n_val == 0 or {6, 12} <= set(steps)), steps
    for snap, step in zip(snaps[:-1], steps):  # the last is the finished job
        shutil.rmtree(run)
        shutil.copytree(snap, run)  # same path: ModelCheckpoint's state names its dir
        train_policy(TrainingPlan.from_cfg(job_cfg(16, 4)), job_data(n_val), run, resume=True)
        assert_same(outcome(run), want, f"resumed from step {step}")


def run_with_kills(run: Path, args: list[str], kills: int, rng: random.Random, timeout: float = 600) -> int:
    """Start the driver, SIGKILL it after a random number of logged steps plus a random delay,
    rerun, ``kills`` times; then let the last run finish. Returns how many kills landed."""
    landed = 0
    env = {**os.environ, "OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1",
           "PYTHONPATH": os.pathsep.join([str(REPO), str(DRIVER.parent), os.environ.get("PYTHONPATH", "")])}
    cmd = [sys.executable, str(DRIVER), str(run), *args]
    for _ in range(kills):
        proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True, env=env)
        wait_rows = rng.randint(1, 6)
        t0 = time.monotonic()
        for line in proc.stdout:
            if line.startswith("step"):
                wait_rows -= 1
                if wait_rows == 0:
                    time.sleep(rng.uniform(0, 0.3))  # a random moment inside the next step(s)
                    break
            if time.monotonic() - t0 > timeout:
                break
        if proc.poll() is None:
            proc.send_signal(signal.SIGKILL)
            landed += 1
        proc.wait()
    proc = subprocess.run(cmd, capture_output=True, text=True, env=env, timeout=timeout)
    assert proc.returncode == 0, proc.stderr[-3000:]
    return landed


def _kill_test(tmp_path, kills: int, max_steps: int, seed: int | None = None) -> None:
    seed = seed if seed is not None else random.SystemRandom().randrange(1 << 30)
    rng = random.Random(seed)
    ref = tmp_path / "ref"
    train_policy(TrainingPlan.from_cfg(job_cfg(max_steps, 3)), job_data(4), ref)
    run = tmp_path / "killed"
    landed = run_with_kills(run, [str(max_steps), "3", "4"], kills, rng)
    assert landed >= min(2, kills), f"kill seed {seed}: only {landed} kills landed before the job finished"
    got, want = outcome(run), outcome(ref)
    assert_same(got, want, f"kill seed {seed} ({landed} kills)")


def test_sigkill_at_random_points_then_rerun_gives_the_uninterrupted_numbers(tmp_path):
    _kill_test(tmp_path, kills=2, max_steps=24)


@pytest.mark.slow
def test_sigkill_at_many_random_points(tmp_path):
    _kill_test(tmp_path, kills=7, max_steps=60)


def test_validation_follows_agrees_with_lightning(tmp_path, monkeypatch):
    """exact_resume.validation_follows reads a private Lightning test; it must predict the
    validations that really run, or a cadence save would land in front of one."""
    import lightning.pytorch as pl

    from dabi_exp.policy import exact_resume

    seen, predicted = [], []

    class Spy(pl.Callback):
        def on_train_batch_end(self, trainer, *args):
            predicted.append((trainer.global_step, exact_resume.validation_follows(trainer)))

        def on_validation_start(self, trainer, *args):
            seen.append(trainer.global_step)

    monkeypatch.setattr(pl.Trainer, "__init__", _with_callback(pl.Trainer.__init__, Spy()))
    train_policy(TrainingPlan.from_cfg(job_cfg(13, 4, val_every=5)), job_data(4), tmp_path)
    assert seen == [5, 10]
    assert [s for s, follows in predicted if follows] == seen


def _with_callback(init, cb):
    def patched(self, *args, callbacks=None, **kwargs):
        return init(self, *args, callbacks=[*(callbacks or []), cb], **kwargs)
    return patched
