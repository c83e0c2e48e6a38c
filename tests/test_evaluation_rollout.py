"""Trial bookkeeping of the evaluator with a scripted env and policy: failures end trials, never runs."""

import numpy as np
import pytest

from dabi_exp.evaluation.rollout import run_trial
from dabi_exp.tasks.put_in_drawer.objects import STAGES
from dabi_exp.policy.inference import TemporalEnsembler


class Obs:
    def __init__(self, t):
        self.images = {"overhead": np.zeros((4, 6, 3), np.uint8), "gripper": np.zeros((4, 6, 3), np.uint8)}
        self.state = np.zeros(15, np.float32)
        self.t = t


class ScriptedEnv:
    """Stage k is reached after `at[k]` steps; optionally raises at step `boom`."""

    joint_limits = (-np.ones(5), np.ones(5))

    def __init__(self, at=(3, 5, 7, 9, 11), boom=None, regress=False):
        self.at, self.boom, self.regress = at, boom, regress
        self.refs = []

    def reset(self, object_name, seed):
        self.n = 0
        return Obs(0.0)

    def step(self, ref):
        self.n += 1
        self.refs.append(ref)
        if self.boom is not None and self.n == self.boom:
            raise RuntimeError("physics exploded")
        flags = {s: self.n >= a for s, a in zip(STAGES, self.at)}
        if self.regress:  # a detector glitch: later stage without the earlier one
            flags = {"open": False, "pick": True}
        return Obs(self.n / 100), flags


class ConstantPolicy:
    camera_names = ["overhead", "gripper"]
    chunk_size = 3

    def __init__(self, value=0.0):
        self.value = value

    def __call__(self, images, state):
        assert images.shape == (2, 3, 4, 6)
        return np.full((3, 15), self.value, np.float32)


def test_completed_trial_stops_at_close():
    out = run_trial(ScriptedEnv(), ConstantPolicy(), TemporalEnsembler(3), "foam_ball", 7, max_steps=100)
    assert out.reason == "completed" and out.steps == 11 and all(out.stages.values())
    assert out.seed == 7 and len(out.inference_ms) == 11


def test_time_limit_keeps_stages_reached():
    out = run_trial(ScriptedEnv(), ConstantPolicy(), None, "foam_ball", 0, max_steps=6)
    assert out.reason == "time limit"
    assert out.stages == {"open": True, "pick": True, "move": False, "place": False, "close": False}


def test_nan_policy_fails_the_trial_not_the_run():
    env = ScriptedEnv()
    out = run_trial(env, ConstantPolicy(np.nan), TemporalEnsembler(3), "foam_ball", 0, max_steps=50)
    assert out.reason == "policy output NaN/inf" and not any(out.stages.values()) and env.refs == []


def test_reference_outside_joint_limits_ends_the_trial():
    out = run_trial(ScriptedEnv(), ConstantPolicy(3.0), None, "foam_ball", 0, max_steps=50)
    assert out.reason.startswith("reference leaves joint limits (joint 0")


def test_sim_exception_is_recorded():
    out = run_trial(ScriptedEnv(boom=6), ConstantPolicy(), None, "glue_jar", 0, max_steps=50)
    assert out.reason == "error: RuntimeError: physics exploded"
    assert out.stages["pick"] and not out.stages["move"]
    assert out.as_json()["error"] == "RuntimeError: physics exploded"


def test_a_policy_error_fails_the_run_not_the_trial():
    class WrongShapePolicy(ConstantPolicy):
        def __call__(self, images, state):
            raise ValueError("images shape (2, 3, 4, 6) != expected (2, 3, 48, 64)")

    with pytest.raises(ValueError, match="images shape"):
        run_trial(ScriptedEnv(), WrongShapePolicy(), None, "foam_ball", 0, max_steps=5)


def test_a_reset_error_fails_the_run():
    class NoReset(ScriptedEnv):
        def reset(self, object_name, seed):
            raise KeyError(object_name)

    with pytest.raises(KeyError):
        run_trial(NoReset(), ConstantPolicy(), None, "teapot", 0, max_steps=5)


def test_an_ensembler_error_fails_the_run():
    with pytest.raises(ValueError, match="chunk must be"):
        run_trial(ScriptedEnv(), ConstantPolicy(), TemporalEnsembler(5), "foam_ball", 0, max_steps=5)


def test_a_clean_trial_has_no_error_field():
    out = run_trial(ScriptedEnv(), ConstantPolicy(), None, "foam_ball", 0, max_steps=3)
    assert out.error is None and "error" not in out.as_json()


def test_stall_ends_a_stuck_trial():
    out = run_trial(ScriptedEnv(at=(2, 10**9, 10**9, 10**9, 10**9)), ConstantPolicy(), None, "foam_ball", 0,
                    max_steps=1000, stall_steps=20)
    assert out.reason == "no stage progress for 20 steps" and out.steps == 22


def test_flags_made_cumulative():
    out = run_trial(ScriptedEnv(regress=True), ConstantPolicy(), None, "foam_ball", 0, max_steps=3)
    assert not any(out.stages.values())


@pytest.mark.parametrize("ensemble", [True, False])
def test_reference_is_the_ensembled_action(ensemble):
    env = ScriptedEnv()
    run_trial(env, ConstantPolicy(0.25), TemporalEnsembler(3) if ensemble else None, "foam_ball", 0, max_steps=2)
    np.testing.assert_allclose(env.refs[0], np.full(15, 0.25))


def test_a_negative_ensemble_m_favours_the_newest_chunks():
    new, old = TemporalEnsembler(4, m=-0.5), TemporalEnsembler(4, m=0.5)
    for ens in (new, old):
        for step in range(4):
            out = ens.update(np.full((4, 1), float(step), np.float32))
    # every chunk is constant at the step it was made, so the mean says whom the weights favour
    assert out[0] < 1.5 < new.update(np.full((4, 1), 4.0, np.float32))[0]
    assert np.all(np.diff(new.weights(4)) > 0) and np.all(np.diff(old.weights(4)) < 0)


@pytest.mark.parametrize("m", [2.0, -1.5, float("nan")])
def test_an_ensemble_m_out_of_range_is_named(m):
    from omegaconf import OmegaConf

    from dabi_exp.evaluation.evaluator import check_eval_cfg
    from dabi_exp.util.config_dir import compose_config

    eval_cfg = compose_config().eval
    OmegaConf.update(eval_cfg, "ensemble_m", m)
    with pytest.raises(ValueError, match=r"eval\.ensemble_m must be a number in \[-1, 1\]"):
        check_eval_cfg(eval_cfg)


def test_each_stage_records_when_it_was_first_reached():
    out = run_trial(ScriptedEnv(), ConstantPolicy(), None, "foam_ball", 0, max_steps=6)
    # stage k is reached at step at[k]; the env's clock is steps / 100 s
    assert out.stage_seconds == {"open": 0.03, "pick": 0.05, "move": None, "place": None, "close": None}
    assert out.as_json()["stage_seconds"] == out.stage_seconds
