"""Evaluation resumes per trial: each finished trial is journaled atomically as it ends, an
interrupted evaluation reruns only the unfinished trials, and its results.json equals an
uninterrupted one (wall-clock fields aside). A toy env keeps it fast; the SIGKILL version in the
sim is in test_exact_resume_pipeline.py (slow)."""

import json
import textwrap
from types import SimpleNamespace

import numpy as np
import pytest
from omegaconf import OmegaConf

from dabi_exp.policy.training import TrainingPlan
from dabi_exp.evaluation import evaluator
from dabi_exp.policy import train_policy
from dabi_exp.policy.synthetic import SyntheticDataModule
from dabi_exp.formats.results import without_wall_clock
from dabi_exp.tasks.seam import Task, TaskEnv

from test_policy_training import make_cfg


class SeededReach(TaskEnv):
    """'reach' when the first joint passes a threshold that each trial's seed moves."""
    camera_names = ("overhead", "gripper")
    camera_hz = 100.0
    joint_limits = (np.full(5, -30.0), np.full(5, 30.0))

    def __init__(self, source_cfg=None):
        pass

    def _obs(self):
        img = np.full((16, 16, 3), 90 + self.k % 7, np.uint8)
        return SimpleNamespace(images={c: img for c in self.camera_names}, state=self.state.astype(np.float32),
                               t=0.01 * self.k)

    def reset(self, object_name, seed):
        self.k, self.state = 0, np.zeros(15)
        self.at = 4.0 + (seed % 5) * 0.4
        self.flags = {"reach": False, "hold": False}
        return self._obs()

    def step(self, action):
        self.k += 1
        self.state = np.asarray(action, dtype=float)
        self.flags["reach"] = self.flags["reach"] or self.state[0] > self.at
        self.flags["hold"] = self.flags["reach"] and self.k > 5
        return self._obs(), dict(self.flags)

    def close(self):
        pass


@pytest.fixture(scope="module")
def checkpoint(tmp_path_factory):
    run = tmp_path_factory.mktemp("run")
    return train_policy(TrainingPlan.from_cfg(make_cfg(max_steps=2)), SyntheticDataModule(image_shape=(16, 16), n_val=0), run)


def _task():
    return Task.from_cfg(OmegaConf.create({
        "name": "reach", "stages": ["reach", "hold"], "title": "Reach", "paper_table": None,
        "objects": {"cube": {"trained": True}, "sphere": {"trained": False}},
        "env": {"_target_": f"{__name__}.SeededReach"}}))


EVAL = OmegaConf.create({"objects": None, "trials": 3, "max_seconds": 0.2, "stall_seconds": None,
                         "temporal_ensemble": True, "ensemble_m": 0.01, "video_trials": [], "device": "cpu",
                         "envs": 1, "base_seed": 2147483648, "placement_seed": 0, "placement_range": 1.0})


def _evaluate(checkpoint, out):
    return evaluator.evaluate_checkpoint(checkpoint, OmegaConf.create({}), EVAL, out, method="m", seed=0,
                                         task=_task())


def test_an_interrupted_evaluation_reruns_only_unfinished_trials(tmp_path, checkpoint, monkeypatch):
    want = _evaluate(checkpoint, tmp_path / "ref")
    assert not (tmp_path / "ref" / "trials").exists()  # the journal goes once results.json is written

    real, calls = evaluator.run_trial, []

    def dies_in_the_fourth(*args, **kwargs):
        calls.append(args[3:5])  # (object, seed)
        if len(calls) == 4:
            raise KeyboardInterrupt("killed mid-trial")  # as a kill would: nothing after this runs
        return real(*args, **kwargs)

    monkeypatch.setattr(evaluator, "run_trial", dies_in_the_fourth)
    out = tmp_path / "eval"
    with pytest.raises(KeyboardInterrupt):
        _evaluate(checkpoint, out)
    journaled = sorted(p.name for p in (out / "trials").glob("0*.json"))
    assert journaled == ["00000_cube_t0.json", "00001_cube_t1.json", "00002_cube_t2.json"]
    assert not (out / "results.json").exists()

    calls.clear()
    got = _evaluate(checkpoint, out)
    assert [c[0] for c in calls] == ["sphere"] * 3  # only the unfinished trials ran
    assert without_wall_clock(got) == without_wall_clock(want)
    on_disk = json.loads((out / "results.json").read_text())
    assert without_wall_clock(on_disk) == without_wall_clock(json.loads((tmp_path / "ref" / "results.json").read_text()))


def test_a_journal_of_other_settings_is_discarded(tmp_path, checkpoint, monkeypatch, caplog):
    out = tmp_path / "eval"
    real, calls = evaluator.run_trial, []

    def dies_in_the_second(*args, **kwargs):
        calls.append(1)
        if len(calls) == 2:
            raise KeyboardInterrupt
        return real(*args, **kwargs)

    monkeypatch.setattr(evaluator, "run_trial", dies_in_the_second)
    with pytest.raises(KeyboardInterrupt):
        _evaluate(checkpoint, out)
    monkeypatch.setattr(evaluator, "run_trial", real)
    global EVAL
    saved, EVAL = EVAL, OmegaConf.merge(EVAL, {"max_seconds": 0.1})
    try:
        with caplog.at_level("WARNING"):
            got = _evaluate(checkpoint, out)
    finally:
        EVAL = saved
    assert "finished trial(s) of another evaluation" in caplog.text
    assert all(t["steps"] <= 10 for o in got["objects"] for t in o["trials"])


def test_a_corrupt_checkpoint_is_named_and_not_evaluated(tmp_path, checkpoint):
    bad = tmp_path / "checkpoints" / "last.ckpt"
    bad.parent.mkdir()
    data = bytearray(checkpoint.read_bytes())
    data[len(data) // 2] ^= 0xFF  # same size, one byte flipped
    bad.write_bytes(bytes(data))
    (bad.parent / "last.ckpt.sha256").write_text(checkpoint.with_name("last.ckpt.sha256").read_text())
    with pytest.raises(ValueError, match=r"last\.ckpt: corrupt: SHA-256 .* does not match its sidecar"):
        _evaluate(bad, tmp_path / "eval")
    assert not (tmp_path / "eval").exists()
