"""How a trial turns chunks into actions: ACT's ensembling (all chunks, or the newest N), and k
actions of each chunk executed open loop; the config checks that guard them."""

import numpy as np
import pytest
from omegaconf import OmegaConf

from dabi_exp.evaluation.evaluator import check_execution_cfg, make_executor
from dabi_exp.evaluation.rollout import run_trial
from dabi_exp.policy.inference import ChunkExecutor, TemporalEnsembler

from test_evaluation_rollout import ConstantPolicy, ScriptedEnv


def _chunks(n, size=6, dim=15, seed=0):
    return np.random.default_rng(seed).normal(size=(n, size, dim)).astype(np.float32)


def test_ensemble_last_none_is_acts_ensemble_bit_for_bit():
    a, b = TemporalEnsembler(6, m=0.01), TemporalEnsembler(6, m=0.01, last=None)
    for c in _chunks(12):
        assert np.array_equal(a.update(c), b.update(c))


def test_ensemble_last_n_uses_only_the_newest_n_chunks():
    chunks = _chunks(8)
    last2 = TemporalEnsembler(6, m=0.0, last=2)
    for t, c in enumerate(chunks):
        got = last2.update(c)
        # m = 0: equal weights over the chunks predicted at steps t-1 and t (the newest two)
        want = chunks[t][0] if t == 0 else 0.5 * (chunks[t - 1][1] + chunks[t][0])
        np.testing.assert_allclose(got, want, rtol=1e-6, atol=1e-6)
    assert last2.stats()["newest_weight"] == pytest.approx((1.0 + 0.5 * 7) / 8)


def test_ensemble_last_out_of_range_is_rejected():
    with pytest.raises(ValueError, match="last N chunks"):
        TemporalEnsembler(6, last=7)


def test_overlap_spread_is_zero_when_chunks_agree():
    ens = TemporalEnsembler(4)
    same = np.tile(np.arange(15, dtype=np.float32), (4, 1))
    for _ in range(6):
        ens.update(same)
    stats = ens.stats()
    assert stats["overlap_angle_std_rad"] == 0.0 and stats["overlap_torque_std"] == 0.0


def test_chunk_executor_plays_k_actions_then_asks_again():
    ex = ChunkExecutor(6, 3)
    chunks = _chunks(3)
    played = []
    for step in range(9):
        if ex.wants_chunk():
            assert step % 3 == 0
            played.append(ex.update(chunks[step // 3]))
        else:
            played.append(ex.update(None))
    want = np.concatenate([chunks[i][:3] for i in range(3)])
    assert np.array_equal(np.stack(played), want)
    stats = ex.stats()
    assert stats["requeries"] == 2  # the first chunk is no re-query
    jump = np.abs(chunks[1][0] - chunks[0][3])[:5].mean()
    assert stats["requery_angle_jump_rad"] == pytest.approx(
        (jump + np.abs(chunks[2][0] - chunks[1][3])[:5].mean()) / 2, abs=1e-5)


def test_chunk_executor_refuses_a_missing_chunk_and_a_bad_k():
    ex = ChunkExecutor(6, 2)
    with pytest.raises(ValueError, match="new chunk is due"):
        ex.update(None)
    with pytest.raises(ValueError, match="execute_k"):
        ChunkExecutor(6, 7)


class CountingPolicy(ConstantPolicy):
    def __init__(self):
        super().__init__(0.0)
        self.calls = 0

    def __call__(self, images, state):
        self.calls += 1
        return super().__call__(images, state)


def test_run_trial_calls_the_policy_once_per_k_steps():
    policy = CountingPolicy()
    out = run_trial(ScriptedEnv(), policy, ChunkExecutor(3, 2), "foam_ball", 0, max_steps=100)
    assert out.steps == 11 and policy.calls == 6  # steps 1, 3, 5, 7, 9, 11
    assert len(out.inference_ms) == 6  # latency is recorded for the calls, not the steps between
    assert out.as_json()["chunks"]["requeries"] == 5
    # a whole chunk executed leaves no overlap to compare at a re-query
    out = run_trial(ScriptedEnv(), CountingPolicy(), ChunkExecutor(3, 3), "foam_ball", 0, max_steps=100)
    assert "chunks" not in out.as_json()


def _eval(**kw):
    base = {"temporal_ensemble": True, "ensemble_m": 0.01, "ensemble_last": None, "execute_k": None,
            "follower_force": True}
    base.update(kw)
    return OmegaConf.create(base)


def test_execution_cfg_names_the_key_and_what_is_wrong():
    with pytest.raises(ValueError, match="execute_k.*temporal_ensemble=false"):
        check_execution_cfg(_eval(execute_k=10))
    with pytest.raises(ValueError, match="ensemble_last.*temporal_ensemble=true"):
        check_execution_cfg(_eval(temporal_ensemble=False, ensemble_last=5))
    with pytest.raises(ValueError, match="execute_k=60 is longer than the policy's chunk"):
        check_execution_cfg(_eval(temporal_ensemble=False, execute_k=60), chunk_size=50)
    with pytest.raises(ValueError, match="ensemble_last=60"):
        check_execution_cfg(_eval(ensemble_last=60), chunk_size=50)
    with pytest.raises(ValueError, match="follower_force must be true or false"):
        check_execution_cfg(_eval(follower_force="yes"))
    with pytest.raises(ValueError, match="execute_k"):
        check_execution_cfg(_eval(temporal_ensemble=False, execute_k=0))


def test_make_executor_picks_the_mode():
    assert isinstance(make_executor(_eval(), 50), TemporalEnsembler)
    assert make_executor(_eval(ensemble_last=5), 50).last == 5
    ex = make_executor(_eval(temporal_ensemble=False, execute_k=25), 50)
    assert isinstance(ex, ChunkExecutor) and ex.k == 25
    assert make_executor(_eval(temporal_ensemble=False), 50) is None
