"""Lock-step evaluation (eval.envs > 1) resumes exactly too: every batched call is padded to the
same row count, a row's answer then depends on its own input only, so a trial's trajectory does
not depend on which trials share its calls, and a resumed evaluation (fewer trials left, other
batch-mates) equals an uninterrupted one, trial for trial."""

import numpy as np
import pytest
import torch
from omegaconf import OmegaConf

from dabi_exp.evaluation import evaluator
from dabi_exp.evaluation.lockstep import run_lockstep
from dabi_exp.evaluation.trial_journal import TrialJournal
from dabi_exp.policy.inference import load_policy
from dabi_exp.formats.results import without_wall_clock

from test_evaluation_resume import EVAL, SeededReach, _task, checkpoint  # noqa: F401 - a fixture


def test_a_row_answers_alike_whatever_shares_its_padded_call(checkpoint):  # noqa: F811
    """The property the padding relies on, on a real Bi-ACT at one thread: same call shape, the
    row's answer is bit-identical at any position and beside any other rows."""
    torch.set_num_threads(1)
    policy = load_policy(checkpoint)
    rng = np.random.default_rng(0)
    shape = (len(policy.camera_names), 3, *policy.image_shape)

    def batch(n):
        return (rng.integers(0, 256, (n, *shape), dtype=np.uint8),
                rng.normal(size=(n, policy.state_dim)).astype(np.float32))

    (image,), (state,) = batch(1)
    answers = []
    for position in (0, 3, 5, 7, 2):
        images, states = batch(8)
        images[position], states[position] = image, state
        answers.append(policy.predict_batch(images, states)[position])
    assert all(np.array_equal(a, answers[0]) for a in answers[1:])


class ShapeRecorder:
    """Answers each row from its own state; records the row count of every call."""
    camera_names = ["overhead", "gripper"]
    chunk_size = 3

    def __init__(self):
        self.rows = []

    def predict_batch(self, images, states):
        self.rows.append(len(images))
        chunk = np.asarray(states, np.float32)[:, None, :].repeat(self.chunk_size, 1)
        chunk[..., 0] += 1.0
        return chunk


def test_lockstep_pads_every_call_to_batch_rows():
    envs = [SeededReach() for _ in range(3)]
    trials = [{"object": "cube", "seed": s} for s in range(5)]  # 5 trials on 3 envs: the tail runs < 3
    policy = ShapeRecorder()
    stages = ["reach", "hold"]
    padded = run_lockstep(envs, policy, trials, lambda: None, max_steps=20, batch_rows=4, stage_order=stages)
    assert set(policy.rows) == {4}
    plain_policy = ShapeRecorder()
    plain = run_lockstep(envs, plain_policy, trials, lambda: None, max_steps=20, stage_order=stages)
    assert min(plain_policy.rows) < 3  # without padding the call shrinks as trials end
    assert [o.steps for o in padded] == [o.steps for o in plain]  # padding rows are dropped
    with pytest.raises(ValueError, match="batch_rows"):
        run_lockstep(envs, policy, trials, lambda: None, max_steps=20, batch_rows=2)


def test_a_killed_lockstep_evaluation_resumes_to_the_same_results(tmp_path, checkpoint, monkeypatch):  # noqa: F811
    torch.set_num_threads(1)
    eval_cfg = OmegaConf.merge(EVAL, {"envs": 4, "trials": 4})  # 8 trials, 4 envs

    def evaluate(out):
        return evaluator.evaluate_checkpoint(checkpoint, OmegaConf.create({}), eval_cfg, out, method="m",
                                             seed=0, task=_task())

    want = evaluate(tmp_path / "ref")
    real_write, written = TrialJournal.write, []

    def killed_after_the_third(self, *args, **kwargs):
        real_write(self, *args, **kwargs)
        written.append(args[0])
        if len(written) == 3:
            raise KeyboardInterrupt("killed with trials still running")

    monkeypatch.setattr(TrialJournal, "write", killed_after_the_third)
    out = tmp_path / "eval"
    with pytest.raises(KeyboardInterrupt):
        evaluate(out)
    monkeypatch.setattr(TrialJournal, "write", real_write)
    assert len(list((out / "trials").glob("0*.json"))) == 3
    got = evaluate(out)
    assert got["timing"]["envs"] == 4  # the evaluation set's batch size, not what the rerun had left
    assert without_wall_clock(got) == without_wall_clock(want)
