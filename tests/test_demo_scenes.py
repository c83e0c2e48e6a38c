"""eval.scenes=demos (each trial is a trained demo's own scene) and eval.follower_force=false
(the follower tracks position only): the two in-distribution diagnostics' plumbing."""

import pytest
import yaml
from omegaconf import OmegaConf

from dabi_exp.evaluation.evaluator import make_eval_env, with_demo_recordings
from dabi_exp.evaluation.placements import check_placement_cfg, demo_scenes, evaluation_set
from dabi_exp.tasks.seam import load_task


def _write_demos(root, pairs):
    for i, (obj, seed) in enumerate(pairs):
        d = root / f"episode_{i:04d}"
        d.mkdir(parents=True)
        (d / "meta.yaml").write_text(yaml.safe_dump({"object": obj, "seed": seed}))
    return root


def _eval(**kw):
    base = {"objects": ["foam_ball", "bottle_cap"], "trials": 3, "base_seed": 2147483648, "placement_seed": 7,
            "placement_range": 1.2, "scenes": "fixed", "demo_recordings": None, "follower_force": True}
    base.update(kw)
    return OmegaConf.create(base)


def _source():
    from test_sim_common import sim_cfg

    return sim_cfg()


def test_demo_scenes_reads_each_demos_object_and_seed_in_episode_order(tmp_path):
    root = _write_demos(tmp_path / "rec", [("foam_ball", 11), ("bottle_cap", 4), ("foam_ball", 2)])
    assert demo_scenes(root) == [("foam_ball", 11), ("bottle_cap", 4), ("foam_ball", 2)]


def test_demos_scenes_are_the_demos_placements_at_range_one(tmp_path):
    pytest.importorskip("pybullet")
    root = _write_demos(tmp_path / "rec", [("foam_ball", 11), ("bottle_cap", 4), ("foam_ball", 2),
                                           ("glue_jar", 5)])
    source, task = _source(), load_task()
    trials = evaluation_set(source, _eval(scenes="demos", demo_recordings=str(root)), seed=0, task=task)
    # only the listed objects, one trial per demo, the demo's own seed, placement range 1 (not 1.2)
    assert [(t.object_name, t.trial, t.seed) for t in trials] == [("foam_ball", 0, 11), ("foam_ball", 1, 2),
                                                              ("bottle_cap", 0, 4)]
    for t in trials:
        assert t.placement == task.placement(source, t.seed, 1.0)
    assert trials[0].placement != task.placement(source, 11, 1.2)
    # the fixed set is untouched by the new keys
    fixed = evaluation_set(source, _eval(), seed=0, task=task)
    assert len(fixed) == 6 and [t.trial for t in fixed[:3]] == [0, 1, 2]


def test_demo_scenes_name_what_is_missing(tmp_path):
    with pytest.raises(ValueError, match=r"no recorded demos under .*nowhere.*eval.demo_recordings"):
        demo_scenes(tmp_path / "nowhere")
    root = tmp_path / "real"
    (root / "episode_0000").mkdir(parents=True)
    (root / "episode_0000" / "meta.yaml").write_text(yaml.safe_dump({"operator": "a person"}))
    with pytest.raises(ValueError, match=r"episode_0000/meta.yaml has no object/seed"):
        demo_scenes(root)
    with pytest.raises(ValueError, match="eval.scenes must be 'fixed'.*'demos'.*got 'train'"):
        check_placement_cfg(_eval(scenes="train"))


def test_with_demo_recordings_fills_only_an_unnamed_demos_root(tmp_path):
    assert with_demo_recordings(_eval(), tmp_path).demo_recordings is None
    assert with_demo_recordings(_eval(scenes="demos"), tmp_path).demo_recordings == str(tmp_path)
    named = _eval(scenes="demos", demo_recordings="/data/mine")
    assert with_demo_recordings(named, tmp_path).demo_recordings == "/data/mine"


def test_follower_force_false_turns_the_sim_envs_force_channel_off():
    pytest.importorskip("pybullet")
    task = load_task()
    on = make_eval_env(task, _source(), _eval())
    off = make_eval_env(task, _source(), _eval(follower_force=False))
    try:
        assert on.force_channel is True and off.force_channel is False
    finally:
        on.close()
        off.close()


def test_follower_force_false_on_an_env_without_one_says_so():
    class NoForceTask:
        name = "wipe_like"

        def make_env(self, source_cfg):
            return object()

    with pytest.raises(ValueError, match="follower_force=false: the wipe_like env has no force channel"):
        make_eval_env(NoForceTask(), None, _eval(follower_force=False))


def test_the_replay_floor_on_the_demos_scenes_is_handed_the_runs_own_recordings(tmp_path, monkeypatch):
    """augment=replay eval.scenes=demos: the pipeline names its recordings to the replay as it does
    to a trained method's evaluation (it once reached the replay without, and failed on None)."""
    from test_configs import make_cfg

    from dabi_exp.run import pipeline

    cfg = make_cfg(["experiment=table2_smoke", "augment=replay", "eval.scenes=demos", "threads=1",
                    f"cache_dir={tmp_path / 'cache'}"])
    cfg = OmegaConf.create(OmegaConf.to_container(cfg, resolve=False))
    del cfg["hydra"]
    cfg.method = "replay"  # ${hydra:...} needs a running app
    got = {}
    monkeypatch.setattr(pipeline, "prepare_recordings", lambda *a, **k: tmp_path / "recordings")
    monkeypatch.setattr(pipeline, "load_dataset", lambda *a, **k: [])
    monkeypatch.setattr(pipeline, "run_table", lambda run_dir: "")
    monkeypatch.setattr(pipeline, "replay_checked",
                        lambda episodes, env_source, eval_cfg, out, **kw: got.setdefault("eval", eval_cfg))
    pipeline.run_pipeline(cfg, tmp_path / "run")
    assert got["eval"].scenes == "demos" and got["eval"].demo_recordings == str(tmp_path / "recordings")
