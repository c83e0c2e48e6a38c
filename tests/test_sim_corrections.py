"""Corrective demonstrations: the scripted operator misses chosen moves by a drawn distance, then
corrects (source=sim_seeing_corrective), and still completes the task."""

import math

import numpy as np
import pytest
from omegaconf import OmegaConf

pytest.importorskip("pybullet")

from test_sim_common import sim_cfg

from dabi_exp.tasks.put_in_drawer.config import check_source_cfg
from dabi_exp.tasks.put_in_drawer.operator import PLAN, TRANSFERS, ScriptedOperator
from dabi_exp.util.config_dir import CONF_DIR


def _operator(op_cfg, seed):
    return ScriptedOperator(op_cfg, None, np.random.default_rng(seed), np.ones(5), 1e-3, (0.14, 0, 0.12), 0.0,
                            variation_rng=np.random.default_rng([seed, 12]))


def _corrective(**kw):
    base = {"operator.correction_prob": 1.0, "operator.correction_error": [0.008, 0.015],
            "operator.correction_moves": ["to_object", "lower_object"], "operator.pause_prob": 0.0}
    base.update(kw)
    return sim_cfg(**base).operator


def test_only_the_listed_moves_miss_by_a_size_in_the_range():
    sizes = []
    for seed in range(20):
        segs = _operator(_corrective(), seed).segments
        corrected = [PLAN[i][0] for kind, i, *_ in segs if kind == "correct"]
        assert corrected == ["to_object", "lower_object"]
        sizes += [float(np.linalg.norm(miss)) for *_, miss in segs if miss is not None]
    assert min(sizes) >= 0.008 and max(sizes) <= 0.015 and np.std(sizes) > 0.001


def test_a_fixed_size_and_no_moves_listed_are_the_old_operator():
    old = sim_cfg(**{"operator.correction_prob": 1.0, "operator.pause_prob": 0.0}).operator
    listed = OmegaConf.merge(old, {"correction_moves": sorted(TRANSFERS)})
    for seed in range(5):
        a, b = _operator(old, seed), _operator(listed, seed)
        assert a.durations == b.durations
        for sa, sb in zip(a.segments, b.segments):
            assert sa[:3] == sb[:3]
            assert (sa[4] is None and sb[4] is None) or np.array_equal(sa[4], sb[4])
            if sa[4] is not None:
                assert math.isclose(float(np.linalg.norm(sa[4])), 0.006)


def test_bad_correction_keys_name_the_key():
    with pytest.raises(ValueError, match=r"correction_moves: unknown move\(s\) \['to_moon'\]"):
        check_source_cfg(sim_cfg(**{"operator.correction_moves": ["to_moon"]}))
    with pytest.raises(ValueError, match=r"correction_error must be >= 0 m \(and low <= high\)"):
        check_source_cfg(sim_cfg(**{"operator.correction_error": [0.02, 0.01]}))
    with pytest.raises(ValueError, match=r"correction_error must be a size in m or \[low, high\]"):
        check_source_cfg(sim_cfg(**{"operator.correction_error": ["a", "b"]}))


def test_the_corrective_source_config_composes_on_sim_seeing():
    cfg = OmegaConf.load(CONF_DIR / "source" / "sim_seeing_corrective.yaml")
    assert list(cfg.operator.correction_moves) == ["to_object", "lower_object"]
    assert cfg.defaults == ["sim_seeing", "_self_"]


@pytest.mark.slow
def test_corrective_demos_still_complete_the_task():
    from dabi_exp.tasks.put_in_drawer.teleop import Teleop

    cfg = sim_cfg(**{"operator.correction_prob": 1.0, "operator.correction_error": [0.008, 0.015],
                     "operator.correction_moves": ["to_object", "lower_object"]})
    rig = Teleop(cfg)
    try:
        done = [rig.run(obj, seed, render=False).success for obj, seed in
                (("foam_ball", 1), ("bottle_cap", 2), ("glue_jar", 3), ("red_bouncy", 4))]
    finally:
        rig.close()
    assert all(done), done
