"""The wipe task (task=wipe, source=sim_wipe), built through the task seam: its stages, its
scripted operator (cleans the patch while holding the force band, with real reaction torques),
marks that vanish from the images as they are wiped, clear config errors, and the whole pipeline
(record, train, evaluate, table) with no Put-in-Drawer file involved."""

import json

import numpy as np
import pytest
from omegaconf import OmegaConf

from dabi_exp.tasks.wipe.scene import WipeSnapshot
from dabi_exp.tasks.wipe.stages import StageTracker, WipeThresholds
from dabi_exp.util.config_dir import CONF_DIR

SOURCE = CONF_DIR / "source" / "sim_wipe.yaml"


def snap(height=0.05, force=0.0, wiped=0.0, xy=(0.17, 0.0)):
    return WipeSnapshot(xy, height, force, wiped, (0.17, 0.0), 0.04)


def test_stages_are_cumulative_and_contact_needs_the_band_soon_after_touching():
    th = WipeThresholds()
    tr = StageTracker(th, (1.0, 5.0))
    assert not any(tr.observe(snap(wiped=1.0), 0.0).values())  # wiped before reaching counts for nothing
    assert tr.observe(snap(height=0.005), 0.1)["reach"]
    tr.observe(snap(height=0.0, force=7.0), 0.2)  # touching, but far too hard
    assert not tr.observe(snap(height=0.0, force=6.0), 1.1)["contact"]
    assert not tr.observe(snap(height=0.0, force=3.0), 1.3)["contact"]  # in band, but 1.1 s after touching
    tr.observe(snap(height=0.05), 1.4)  # lifted off: a new touch opens a new window
    tr.observe(snap(height=0.0, force=0.5), 1.5)
    flags = tr.observe(snap(height=0.0, force=2.0), 1.8)
    assert flags["contact"] and not flags["half"]
    assert tr.observe(snap(height=0.0, force=2.0, wiped=0.6), 2.0)["half"]
    flags = tr.observe(snap(height=0.0, force=2.0, wiped=0.95), 3.0)
    assert flags["clean"] and not flags["lift"]
    assert all(tr.observe(snap(height=0.05, wiped=0.95), 3.1).values())


def test_far_from_the_patch_nothing_is_reached():
    tr = StageTracker(WipeThresholds(), (1.0, 5.0))
    assert not tr.observe(snap(height=0.0, force=2.0, xy=(0.30, 0.10)), 0.0)["reach"]


@pytest.fixture(scope="module")
def demo():
    from dabi_exp.tasks.wipe.recorder import WipeTeleop

    rig = WipeTeleop(OmegaConf.load(SOURCE))
    try:
        yield rig.run("marker_red", 2, render=True)
    finally:
        rig.close()


def test_the_operator_cleans_the_patch_inside_the_force_band(demo):
    episode, flags = demo
    meta = episode.meta
    assert all(flags.values()), flags
    assert meta["wiped_share"] >= 0.9
    assert 1.0 <= meta["force_median_n"] <= 5.0 and meta["force_in_band_share"] >= 0.8
    assert abs(meta["force_median_n"] - meta["operator_force_n"]) < 1.0  # it presses as hard as it aims
    # the contact is in the recorded torques: the follower pushes on the table, the leader on the
    # hand, and action-reaction holds (tau_l + tau_f ~ 0)
    from dabi_exp.source.sim.demos import force_ratio

    wiping = np.abs(episode.follower[:, 11]) > 0.1  # joint 2's reaction torque
    assert wiping.mean() > 0.2
    assert force_ratio(episode.leader[wiping], episode.follower[wiping], slice(0, 4)) < 0.3
    assert episode.follower[wiping, 11].mean() > 0.1 > -0.1 > episode.leader[wiping, 11].mean()
    assert episode.leader.shape == episode.follower.shape == (len(episode.robot_t), 15)


def test_wiped_marks_vanish_from_the_images(demo):
    episode, _ = demo
    frames = episode.cameras["overhead"].frames
    red = lambda img: int(np.sum((img[..., 0] > 150) & (img[..., 1] < 80) & (img[..., 2] < 80)))
    assert red(frames[0]) > 10  # the marks are visible before wiping
    assert red(frames[-1]) <= 0.1 * red(frames[0])


def test_a_rollout_of_the_demos_leader_at_its_seed_wipes_it_again(demo):
    from dabi_exp.tasks.wipe.env import WipeEnv

    episode, flags = demo
    env = WipeEnv(OmegaConf.load(SOURCE), render=False)
    try:
        env.reset("marker_red", 2)
        for k in range(10, len(episode.leader), 10):
            _, stages = env.step(episode.leader[k])
        assert stages == flags and env.placement_record()["patch_xy"] == episode.meta["patch_xy"]
        env.reset("marker_red", 3)  # another seed moves the patch
        assert env.placement_record()["patch_xy"] != episode.meta["patch_xy"]
    finally:
        env.close()


@pytest.mark.parametrize("key,value,match", [
    ("objects", ["ink_blot", "tea_stain"], r"source\.objects: unknown patch\(es\) \['tea_stain'\]"),
    ("operator.force_range", [0.5, 3.0], r"source\.operator\.force_range=.* inside the band"),
    ("scene.force_max", 0.5, r"source\.scene\.force_min=1\.0 must be below force_max=0\.5"),
    ("stages.clean", 0.3, r"source\.stages: need 0 < half <= clean <= 1"),
])
def test_bad_wipe_settings_name_the_key(key, value, match):
    from dabi_exp.tasks.wipe.rig import WipeRig

    cfg = OmegaConf.load(SOURCE)
    OmegaConf.update(cfg, key, value)
    with pytest.raises(ValueError, match=match):
        WipeRig(cfg)


def test_the_wipe_task_runs_the_whole_pipeline(tmp_path):
    """Record (the task's recorder), train, evaluate (a policy and blind replay) and table it."""
    from dabi_exp.report import run_table
    from dabi_exp.run.pipeline import run_pipeline
    from dabi_exp.util.config_dir import compose_config

    runs = {}
    for method in ("downsample", "replay"):
        cfg = compose_config(overrides=[
            "experiment=table2_smoke", "task=wipe", "source=sim_wipe", f"augment={method}", f"method={method}",
            "source.objects=[ink_blot]", "source.demos_per_object=1", f"cache_dir={tmp_path / 'cache'}",
            "trainer.max_steps=2", "trainer.val_check_interval=2", "data.val_fraction=0.0",
            "eval.objects=[ink_blot,soot_grey]", "eval.trials=1", "eval.max_seconds=0.3", "threads=1"])
        runs[method] = run = tmp_path / method
        results = run_pipeline(cfg, run)
        assert results["task"] == "wipe" and results["stages"] == ["reach", "contact", "half", "clean", "lift"]
        trials = [t for o in results["objects"] for t in o["trials"]]
        assert len(trials) == 2 and all("patch_xy" in t["placement"] for t in trials)
    episode_meta = next((tmp_path / "cache" / "recordings").glob("sim-*/episode_0000/meta.yaml")).read_text()
    assert "patch_xy" in episode_meta and "force_median_n" in episode_meta
    table = run_table(runs["downsample"])
    assert "Wipe" in table and "Clean" in table and "Grey soot" in table
    replayed = json.loads((runs["replay"] / "eval" / "results.json").read_text())
    assert {t["replayed_object"] for o in replayed["objects"] for t in o["trials"]} == {"ink_blot"}


def test_the_operators_strokes_follow_the_patch_and_its_yaw():
    """The planned pressing path covers the patch's marks and stays near it, so where the patch
    lies and how it is turned decides the path (what the cameras must tell the policy)."""
    import math

    from dabi_exp.tasks.wipe.operator import WipeOperator
    from dabi_exp.tasks.wipe.patches import PATCHES
    from dabi_exp.tasks.wipe.rig import HOME_XYZ

    cfg = OmegaConf.load(SOURCE)
    size = PATCHES["marker_red"].size

    def pressed_path(xy, yaw):
        op = WipeOperator(cfg.operator, xy, yaw, size, np.random.default_rng(0), np.ones(5), 1e-3, HOME_XYZ, -0.004)
        pts, p0 = [], np.asarray(HOME_XYZ, float)
        for end, _, pressing in op.segments:
            if pressing:
                pts += [p0 + a * (end - p0) for a in np.linspace(0, 1, 20)]
            p0 = end
        return np.array(pts)[:, :2]

    for yaw in (0.0, 0.7, 2.0):
        path = pressed_path((0.17, 0.01), yaw)
        # in the patch's own frame the path stays within its half-extents plus the eraser's reach
        c, s = math.cos(yaw), math.sin(yaw)
        d = path - [0.17, 0.01]
        u, v = d @ [c, s], d @ [-s, c]
        assert np.abs(u).max() <= size[0] / 2 + 0.02 and np.abs(v).max() <= size[1] / 2 + 0.02
    a, b = pressed_path((0.17, 0.01), 0.0), pressed_path((0.17, 0.01), 1.2)
    n = min(len(a), len(b))
    assert np.abs(a[:n] - b[:n]).max() > 0.01  # another yaw, another path
