"""Placement variation, person-like operator variation, camera timing (recording and rollout),
the fixed evaluation set and blind replay."""

import json

import numpy as np
import pytest
from omegaconf import OmegaConf

pytest.importorskip("pybullet")

from test_sim_common import sim_cfg

from dabi_exp.augment import AugmentConfigError, Dabi, Downsample, Nearest
from dabi_exp.evaluation.placements import evaluation_set, trial_seed
from dabi_exp.formats.recording import load_episode, save_episode, write_dataset_info
from dabi_exp.source.sim.camera_timing import CameraTiming
from dabi_exp.tasks.put_in_drawer.operator import ScriptedOperator
from dabi_exp.tasks.put_in_drawer.placement import draw_placement, in_demo_range, nominal
from dabi_exp.source.sim.demos import demo_seed
from dabi_exp.tasks.put_in_drawer.recorder import to_episode
from dabi_exp.tasks.put_in_drawer.teleop import Teleop

IDEAL = {"camera.latency_s": 0.0, "camera.jitter_s": 0.0, "camera.drop_prob": 0.0}


def eval_cfg(**kw):
    base = OmegaConf.load(sim_cfg.__globals__["CONF"].parents[1] / "eval" / "default.yaml")
    for k, v in kw.items():
        OmegaConf.update(base, k, v)
    return base


def run_demo(seconds=0.3, seed=4, obj="foam_ball", render=True, **overrides):
    rig = Teleop(sim_cfg(**overrides))
    try:
        return rig.run(obj, seed, render=render, max_seconds=seconds)
    finally:
        rig.close()


# -- placements ----------------------------------------------------------------------------------
def test_placements_stay_in_their_ranges_and_vary():
    scene = sim_cfg().scene
    base = nominal(scene)
    j, cj = float(scene.object_jitter), float(scene.cabinet_jitter)
    assert j >= 0.02 and cj >= 0.01  # the default scene moves the object and the cabinet
    pls = [draw_placement(scene, s) for s in range(300)]
    obj = np.array([p.object_xy for p in pls]) - base.object_xy
    cab = np.array([p.cabinet_xy for p in pls]) - base.cabinet_xy
    yaw = np.array([p.object_yaw for p in pls])
    assert np.abs(obj).max() <= j and np.abs(cab).max() <= cj and np.abs(yaw).max() <= scene.yaw_jitter
    assert np.all(obj.std(0) > 0.45 * j) and np.all(cab.std(0) > 0.45 * cj)  # uniform: std = 0.577 j
    assert all(in_demo_range(scene, p) for p in pls)
    wide = [draw_placement(scene, s, range_scale=1.2) for s in range(300)]
    wobj = np.array([p.object_xy for p in wide]) - base.object_xy
    assert np.abs(wobj).max() <= 1.2 * j and np.abs(wobj).max() > j
    outside = sum(not in_demo_range(scene, p) for p in wide)
    assert 0.2 * len(wide) < outside < 0.8 * len(wide)


def test_placements_keep_the_object_clear_of_the_drawer():
    from dabi_exp.tasks.put_in_drawer.assets import CabinetGeometry
    from dabi_exp.tasks.put_in_drawer.placement import DRAWER_HALF_WIDTH, clearance

    g = CabinetGeometry()
    assert DRAWER_HALF_WIDTH == pytest.approx(g.inner_half_y + 0.006)
    scene = sim_cfg().scene
    no_rule = sim_cfg(**{"scene.object_clearance": 0.0}).scene
    redrawn = 0
    for s in range(300):
        for scale in (1.0, 1.2):
            pl = draw_placement(scene, s, scale)
            assert clearance(pl) >= scene.object_clearance
            free = draw_placement(no_rule, s, scale)
            if clearance(free) >= scene.object_clearance:
                assert free == pl  # an accepted first draw is the placement of before the rule
            else:
                redrawn += 1
    assert 0 < redrawn < 0.3 * 600
    with pytest.raises(ValueError, match="object_clearance"):
        draw_placement(sim_cfg(**{"scene.object_clearance": 0.5}).scene, 0)


def test_moving_the_cabinet_never_moves_the_object():
    # (object_clearance off: with it, a redraw forced by the cabinet moves the object too)
    moving = sim_cfg(**{"scene.object_clearance": 0.0}).scene
    still = sim_cfg(**{"scene.cabinet_jitter": 0.0, "scene.object_clearance": 0.0}).scene
    for s in range(20):
        a, b = draw_placement(moving, s), draw_placement(still, s)
        assert a.object_xy == b.object_xy and a.object_yaw == b.object_yaw
        assert b.cabinet_xy == (still.cabinet_x, still.cabinet_y) and a.cabinet_xy != b.cabinet_xy


def test_demo_meta_records_its_placement_and_the_scene_is_built_there(tmp_path):
    import pybullet as p

    seed = demo_seed(0, 1, 0, 0)
    rig = Teleop(sim_cfg())
    try:
        r = rig.run("red_bouncy", seed, render=True, max_seconds=0.2)
        pos, _ = p.getBasePositionAndOrientation(rig.scene.cabinet, physicsClientId=rig.scene.client)
    finally:
        rig.close()
    pl = draw_placement(sim_cfg().scene, seed)
    np.testing.assert_allclose(pos[:2], pl.cabinet_xy, atol=1e-9)
    write_dataset_info(tmp_path, robot_hz=1000, cameras={"overhead": 100, "gripper": 100})
    ep = load_episode(save_episode(to_episode(r, 0, 0), tmp_path / "episode_0000"))
    assert ep.meta["object_xy"] == pytest.approx(list(pl.object_xy))
    assert ep.meta["object_yaw"] == pytest.approx(pl.object_yaw)
    assert ep.meta["cabinet_xy"] == pytest.approx(list(pl.cabinet_xy))
    assert ep.meta["camera_timing"]["latency_s"] == pytest.approx(0.03)


# -- operator ------------------------------------------------------------------------------------
def test_operator_varies_like_a_person():
    op_cfg = sim_cfg(**{"operator.pause_prob": 1.0, "operator.correction_prob": 1.0}).operator
    ops = [ScriptedOperator(op_cfg, None, np.random.default_rng(s), np.ones(5), 1e-3, (0.14, 0, 0.12), 0.0,
                            variation_rng=np.random.default_rng([s, 12])) for s in range(30)]
    speeds = np.array([o.speed for o in ops])
    assert speeds.min() >= 0.8 and speeds.max() <= 1.2 and speeds.std() > 0.05
    kinds = [k for k, *_ in ops[0].segments]
    assert kinds.count("pause") == 16 and kinds.count("correct") == 4  # one per transfer move
    assert len({round(o.duration, 6) for o in ops}) == len(ops)
    bows = [b for o in ops for _, _, _, b, _ in o.segments if b is not None]
    assert bows and all(b[2] >= 0 for b in bows)  # paths bow sideways and up, never down
    neutral = sim_cfg(**{"operator.pause_prob": 0.0, "operator.correction_prob": 0.0}).operator
    calm = ScriptedOperator(neutral, None, np.random.default_rng(0), np.ones(5), 1e-3, (0.14, 0, 0.12), 0.0,
                            variation_rng=np.random.default_rng([0, 12]))
    assert {k for k, *_ in calm.segments} == {"move"}


def test_neutral_variation_keys_record_the_demo_of_before():
    """sim_fixed's values reproduce a demo of a config that has none of the new keys."""
    fixed = {**IDEAL, "scene.cabinet_jitter": 0.0, "scene.object_jitter": 0.01,
             "operator.speed_range": [1.0, 1.0], "operator.path_noise": 0.0,
             "operator.pause_prob": 0.0, "operator.correction_prob": 0.0}
    old = sim_cfg(**fixed)
    for key in ("speed_range", "path_noise", "pause_prob", "pause_s", "correction_prob", "correction_error"):
        old.operator.pop(key)
    old.pop("camera")
    old.scene.pop("cabinet_jitter")
    old.scene.pop("cabinet_y")
    a = run_demo(1.5, seed=9, **fixed)
    rig = Teleop(old)
    try:
        b = rig.run("foam_ball", 9, render=True, max_seconds=1.5)
    finally:
        rig.close()
    np.testing.assert_array_equal(a.leader, b.leader)
    np.testing.assert_array_equal(a.frames["gripper"], b.frames["gripper"])


# -- camera timing -------------------------------------------------------------------------------
def test_latency_shifts_what_a_frame_shows_not_its_timestamp():
    a = run_demo(0.3, **IDEAL)
    b = run_demo(0.3, **{**IDEAL, "camera.latency_s": 0.03})
    np.testing.assert_array_equal(a.leader, b.leader)  # rendering never touches the physics
    for c in ("overhead", "gripper"):
        np.testing.assert_array_equal(a.frame_t[c], b.frame_t[c])
        # frame i shows the scene of tick 10 i - 30 = frame i - 3 of an ideal camera
        np.testing.assert_array_equal(b.frames[c][3:], a.frames[c][:-3])
        np.testing.assert_array_equal(b.frames[c][:3], np.repeat(a.frames[c][:1], 3, 0))
    assert not np.array_equal(a.frames["gripper"], b.frames["gripper"])


def test_timestamp_jitter_statistics():
    timing = CameraTiming(jitter_s=0.002, robot_hz=1000, camera_hz=100)
    sched = timing.schedule(200_001, seed=1, camera_index=0)
    nominal_t = np.arange(len(sched.t)) / 100
    u = (sched.t - nominal_t)[1:-1]  # the first/last stamps are clamped into the robot span
    assert np.abs(u).max() <= 0.002
    assert abs(u.mean()) < 5e-5
    assert u.std() == pytest.approx(0.002 / np.sqrt(3), rel=0.03)  # uniform +-j
    assert np.all(np.diff(sched.t) > 0)
    other = timing.schedule(200_001, seed=1, camera_index=1)
    assert not np.array_equal(other.t, sched.t)  # each camera draws its own
    np.testing.assert_array_equal(timing.schedule(200_001, 1, 0).t, sched.t)  # deterministic


def test_dropped_frames_are_missing_and_index_methods_refuse_them(tmp_path):
    timing = CameraTiming(drop_prob=0.2, robot_hz=1000, camera_hz=100)
    sched = timing.schedule(100_001, seed=3, camera_index=0)
    assert len(sched.t) / 10_001 == pytest.approx(0.8, abs=0.02)
    assert len(CameraTiming().schedule(100_001, 3, 0).t) == 10_001
    r = run_demo(0.5, **{**IDEAL, "camera.drop_prob": 0.3})
    write_dataset_info(tmp_path, robot_hz=1000, cameras={"overhead": 100, "gripper": 100})
    ep = load_episode(save_episode(to_episode(r, 0, 0), tmp_path / "episode_0000"))
    frame_t = ep.cameras["overhead"].t
    assert 20 <= len(frame_t) < 51 and len(ep.cameras["overhead"].frames) == len(frame_t)
    assert sum(ep.meta["camera_timing"]["dropped"].values()) == 102 - len(frame_t) - len(ep.cameras["gripper"].t)
    for method in (Downsample(), Dabi()):
        with pytest.raises(AugmentConfigError, match="augment=nearest"):
            method.plans(ep.robot_t, frame_t)
    for plan in Nearest().plans(ep.robot_t, frame_t):  # timestamps anchor each frame
        kept = plan >= 0
        assert np.all(np.abs(ep.robot_t[plan[kept]] - frame_t[kept]) <= 0.0061)


def test_bad_camera_timing_names_the_key():
    from dabi_exp.tasks.put_in_drawer.config import check_source_cfg

    with pytest.raises(ValueError, match="source.camera.jitter_s"):
        check_source_cfg(sim_cfg(**{"camera.jitter_s": 0.006}))
    with pytest.raises(ValueError, match="source.camera.drop_prob"):
        check_source_cfg(sim_cfg(**{"camera.drop_prob": 1.0}))
    with pytest.raises(ValueError, match="source.scene.cabinet_jitter"):
        check_source_cfg(sim_cfg(**{"scene.cabinet_jitter": -0.01}))


def rollout(cfg, seed=2, steps=8):
    from dabi_exp.tasks.put_in_drawer.env import PutInDrawerEnv

    env = PutInDrawerEnv(cfg)
    try:
        obs = env.reset("eye_cream", seed)
        hold = obs.state.copy()
        hold[10:] = 0
        out = [obs]
        for _ in range(steps):
            obs, _ = env.step(hold)
            out.append(obs)
        return out
    finally:
        env.close()


def test_rollout_gets_the_latest_arrived_frame_and_the_state_now():
    ideal = rollout(sim_cfg(**IDEAL))
    late = rollout(sim_cfg(**{**IDEAL, "camera.latency_s": 0.03}))
    for s, (a, b) in enumerate(zip(ideal, late)):
        np.testing.assert_array_equal(a.state, b.state)  # the state is read at the query tick
        assert b.image_t["overhead"] == pytest.approx(s / 100)
        np.testing.assert_array_equal(b.images["gripper"], ideal[max(s - 3, 0)].images["gripper"])
    jitter = rollout(sim_cfg(**{"camera.jitter_s": 0.004}), steps=30)
    lags = np.array([o.t - o.image_t[c] for o in jitter for c in o.image_t])
    assert np.all(lags >= 0) and np.all(lags < 0.01 + 0.004 + 1e-9)
    # stamped late (u > 0), the frame due now has not arrived: the policy gets the one before
    assert 0.2 < np.mean(lags > 0.005) < 0.8


# -- the fixed evaluation set --------------------------------------------------------------------
def test_evaluation_set_is_one_set_for_every_training_seed():
    source, ev = sim_cfg(), eval_cfg()
    sets = [evaluation_set(source, ev, seed) for seed in (0, 1, 7)]
    assert sets[0] == sets[1] == sets[2]
    assert len(sets[0]) == 8 * ev.trials  # eval.objects null: every object of Put-in-Drawer
    seeds = {t.seed for t in sets[0]}
    assert len(seeds) == len(sets[0]) and min(seeds) >= 2**31  # one per trial, above every demo seed
    inside = [t.placement["in_demo_range"] for t in sets[0]]
    assert any(inside) and not all(inside)  # some placements lie outside the demos' range
    other = evaluation_set(source, eval_cfg(placement_seed=1), 0)
    assert {t.seed for t in other}.isdisjoint(seeds)
    legacy = eval_cfg(placement_seed=None)
    assert trial_seed(legacy, 1, 0) != trial_seed(legacy, 0, 0)  # before the fixed set: per seed


def test_replay_results_record_each_trial_placement(tmp_path):
    from dabi_exp.evaluation.replay import evaluate_replay
    from dabi_exp.formats.results import load_results

    cfg = sim_cfg()
    r = run_demo(0.4, seed=5, obj="foam_ball", render=True)
    write_dataset_info(tmp_path / "rec", robot_hz=1000, cameras={"overhead": 100, "gripper": 100})
    ep = load_episode(save_episode(to_episode(r, 0, 0), tmp_path / "rec" / "episode_0000"))
    ev = eval_cfg(objects=["foam_ball", "bottle_cap"], trials=2, max_seconds=0.1)
    evaluate_replay([ep], cfg, ev, tmp_path / "eval", method="replay", seed=3)
    res = load_results(tmp_path / "eval" / "results.json")
    expected = evaluation_set(cfg, ev, seed=0)  # the same set whatever the training seed
    got = [(o["object"], t["seed"], t["placement"]) for o in res["objects"] for t in o["trials"]]
    assert got == [(t.object_name, t.seed, json.loads(json.dumps(t.placement))) for t in expected]
    trial = res["objects"][1]["trials"][0]
    assert trial["replayed"] == "episode_0000" and trial["replayed_object"] == "foam_ball"
    assert trial["steps"] == 10 and res["method"] == "replay"
    assert res["provenance"]["code_version"]  # the commit that replayed, for the archive's clean check
