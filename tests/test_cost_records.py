"""Every job records what it cost in its own files: training.json's cpu_seconds / wall_seconds
(carried across a resume), results.json's timing.cpu_seconds, and the CPU capability in every
provenance (numbers are bit-reproducible only at the same capability and thread count)."""

import json

import torch

from dabi_exp.policy.training import TrainingPlan
from dabi_exp.policy import train_policy
from dabi_exp.policy.synthetic import SyntheticDataModule
from dabi_exp.util.provenance import provenance
from dabi_exp.util.cpu_clock import CostClock, process_tree_cpu_seconds

from test_evaluation_resume import EVAL, _task
from test_policy_training import make_cfg


def _burn(seconds=0.05):
    t0 = process_tree_cpu_seconds()
    x = 0
    while process_tree_cpu_seconds() - t0 < seconds:
        x += 1
    return x


def test_cost_clock_counts_cpu_and_adds_the_prior():
    clock = CostClock(prior_cpu_seconds=10.0, prior_wall_seconds=20.0).start()
    _burn()
    assert 10.04 < clock.cpu_seconds() < 12.0 and clock.wall_seconds() > 20.0
    assert set(clock.as_json()) == {"cpu_seconds", "wall_seconds"}


def test_training_json_records_cpu_and_a_resume_adds_to_it(tmp_path):
    train_policy(TrainingPlan.from_cfg(make_cfg(max_steps=4)), SyntheticDataModule(n_val=0), tmp_path)
    first = json.loads((tmp_path / "training.json").read_text())
    assert first["cpu_seconds"] > 0 and first["wall_seconds"] > 0
    ckpt = torch.load(tmp_path / "checkpoints" / "last.ckpt", map_location="cpu", weights_only=False)
    carried = next(v for k, v in ckpt["callbacks"].items() if "TrainingCostCallback" in k)
    assert carried["cpu_seconds"] > 0
    train_policy(TrainingPlan.from_cfg(make_cfg(max_steps=7)), SyntheticDataModule(n_val=0), tmp_path, resume=True)
    second = json.loads((tmp_path / "training.json").read_text())
    # the resumed job's record covers the first attempt (up to its checkpoint) and its own work
    assert second["cpu_seconds"] > carried["cpu_seconds"]
    assert second["wall_seconds"] > carried["wall_seconds"]


def test_results_json_records_the_evaluations_cpu(tmp_path):
    from dabi_exp.evaluation import evaluator

    ckpt = train_policy(TrainingPlan.from_cfg(make_cfg(max_steps=2)), SyntheticDataModule(image_shape=(16, 16), n_val=0), tmp_path / "run")
    results = evaluator.evaluate_checkpoint(ckpt, {}, EVAL, tmp_path / "eval", method="m", seed=0, task=_task())
    timing = results["timing"]
    assert timing["cpu_seconds"] > 0 and timing["trials_resumed"] == 0
    assert results["provenance"]["cpu_capability"] == torch.backends.cpu.get_cpu_capability()


def test_provenance_names_the_cpu_capability():
    p = provenance()
    assert p["cpu_capability"] == torch.backends.cpu.get_cpu_capability() and p["cpu_capability"]
