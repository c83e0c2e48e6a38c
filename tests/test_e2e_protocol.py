"""End to end: the train app under both protocols at smoke size, with real rollouts (slow)."""

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

REPO = Path(__file__).resolve().parents[1]
pytestmark = pytest.mark.slow


def train(run_dir, cache, *overrides):
    env = {**os.environ, "DABI_CACHE": str(cache)}
    cmd = [sys.executable, "-m", "dabi_exp.train", "experiment=table2_smoke", "augment=dabi", "threads=1",
           f"hydra.run.dir={run_dir}", "eval.objects=[foam_ball]", *overrides]
    proc = subprocess.run(cmd, cwd=REPO, env=env, capture_output=True, text=True, timeout=900)
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:]
    return proc.stdout + proc.stderr


def test_budget_curve_and_best_val_from_one_run_each(tmp_path):
    cache = tmp_path / "cache"
    # the clean protocol: equal steps, last checkpoint, a budget curve from the same run
    equal = tmp_path / "equal"
    log = train(equal, cache, "data.val_fraction=0", "trainer.max_steps=6", "eval.curve_steps=[3,6]")
    assert "trainer.budget=steps: 6 optimizer steps" in log
    primary = json.loads((equal / "eval/results.json").read_text())
    assert primary["checkpoint_rule"] == "last" and primary["checkpoint_step"] == 6 and primary["steps"] == 6
    assert primary["training"]["optimizer_steps"] == 6 and primary["curve"] is False
    for step in (3, 6):
        point = json.loads((equal / f"eval/step_{step}/results.json").read_text())
        assert point["checkpoint_step"] == step and point["steps"] == step and point["curve"] is True
    assert (equal / "checkpoints/step_3.ckpt").is_file()
    resolved = yaml.safe_load((equal / "config_resolved.yaml").read_text())
    assert resolved["training_run"]["optimizer_steps"] == 6 and resolved["trainer"]["budget"] == "steps"

    # ACT's protocol: copies as episodes, epochs, best-val; 2 demos x 10 copies, 80/20 -> 16 train
    # copies = 2 steps per epoch at batch 8
    act = tmp_path / "act"
    log = train(act, cache, "data.split=copies", "data.val_fraction=0.2", "data.sampling=episodes",
                "trainer.budget=epochs", "trainer.epochs=3", "trainer.val_check_interval=null",
                "trainer.check_val_every_n_epoch=1", "eval.checkpoint=best_val")
    assert "3 epochs x 2 steps (16 items per epoch, data.sampling=episodes) = 6 optimizer steps" in log
    results = json.loads((act / "eval/results.json").read_text())
    assert results["checkpoint_rule"] == "best_val" and results["checkpoint_selected_by"] == "best_val"
    assert results["checkpoint_step"] in (2, 4, 6) and "checkpoint_val_loss" in results
    assert results["training"]["budget"]["planned_steps"] == 6 and results["training"]["epochs_run"] == 3
