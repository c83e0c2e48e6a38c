"""Sim demos in the §3 recording format; determinism; config validation; rollout env."""

import numpy as np
import pytest

pytest.importorskip("pybullet")

from test_sim_common import sim_cfg

from dabi_exp.tasks.put_in_drawer.objects import STAGES
from dabi_exp.formats.recording import load_dataset, load_episode, save_episode, write_dataset_info
from dabi_exp.tasks.put_in_drawer.config import check_source_cfg
from dabi_exp.tasks.put_in_drawer.env import PutInDrawerEnv
from dabi_exp.source.sim.demos import SimRecordingError, demo_seed
from dabi_exp.tasks.put_in_drawer.recorder import record_sim_dataset, to_episode
from dabi_exp.tasks.put_in_drawer.teleop import Teleop


@pytest.fixture(scope="module")
def rig():
    r = Teleop(sim_cfg())
    yield r
    r.close()


def test_short_demo_round_trips_through_loader(tmp_path):
    ideal = Teleop(sim_cfg(**{"camera.latency_s": 0.0, "camera.jitter_s": 0.0}))
    try:
        r = ideal.run("pink_bouncy", 5, render=True, max_seconds=0.3)
    finally:
        ideal.close()
    assert r.robot_t[0] == 0 and len(r.robot_t) == 301
    for c in ("overhead", "gripper"):
        np.testing.assert_array_equal(r.frame_t[c], np.arange(31) / 100)
        np.testing.assert_array_equal(r.robot_t[::10], r.frame_t[c])  # ideal camera: synchronised streams
    write_dataset_info(tmp_path, robot_hz=1000, cameras={"overhead": 100, "gripper": 100})
    path = save_episode(to_episode(r, 0, 0), tmp_path / "episode_0000")
    ep = load_episode(path)
    np.testing.assert_array_equal(ep.leader, r.leader)
    np.testing.assert_array_equal(ep.follower, r.follower)
    for c in ("overhead", "gripper"):
        np.testing.assert_array_equal(np.asarray(ep.cameras[c].frames), r.frames[c])
        assert ep.cameras[c].frames.shape == (31, 24, 32, 3)
    assert ep.meta["source"] == "sim" and ep.meta["object"] == "pink_bouncy" and ep.meta["trained"]


def test_same_seed_same_recording(rig):
    a = rig.run("foam_ball", 7, render=True, max_seconds=1.0)
    b = rig.run("foam_ball", 7, render=True, max_seconds=1.0)
    c = rig.run("foam_ball", 8, render=False, max_seconds=1.0)
    np.testing.assert_array_equal(a.leader, b.leader)
    np.testing.assert_array_equal(a.follower, b.follower)
    for k in a.frames:
        np.testing.assert_array_equal(a.frames[k], b.frames[k])
    assert not np.array_equal(a.leader, c.leader)


def test_frames_are_rgb_and_not_blank(rig):
    r = rig.run("red_bouncy", 0, render=True, max_seconds=0.05)
    for c, f in r.frames.items():
        assert f.dtype == np.uint8 and f.shape[-1] == 3
        assert f[0].std() > 5, c  # something is in view


def test_record_dataset_writes_loadable_successful_demo(tmp_path):
    cfg = sim_cfg(objects=["black_bouncy"])
    paths = record_sim_dataset(cfg, tmp_path / "ds", progress=False)
    assert [p.name for p in paths] == ["episode_0000"]
    assert (tmp_path / "ds" / "dataset.yaml").is_file()
    (ep,) = load_dataset(tmp_path / "ds")
    assert ep.meta["stages"] == {s: True for s in STAGES}
    assert ep.meta["seed"] == demo_seed(0, 3, 0, ep.meta["attempt"])
    assert 8 < ep.duration < 25


def test_record_dataset_gives_up_with_clear_error(tmp_path):
    cfg = sim_cfg(objects=["foam_ball"], max_attempts=1)
    cfg.stages.open_min = 0.5  # more than the drawer's travel: no demo can pass
    cfg.stages.close_max = 0.01
    cfg.operator.time_scale = 0.3
    with pytest.raises(SimRecordingError, match="foam_ball"):
        record_sim_dataset(cfg, tmp_path / "ds", progress=False)


@pytest.mark.parametrize("key,value,match", [
    ("objects", ["foam_ball", "teapot"], "source.objects"),
    ("camera_hz", 300, "camera_hz"),
    ("robot_hz", 0, "robot_hz"),
    ("camera_hz", -100, "camera_hz"),
    ("demos_per_object", 0, "demos_per_object"),
    ("image.height", 0, "image.height"),
])
def test_bad_config_values_name_the_key(key, value, match):
    with pytest.raises(ValueError, match=match):
        check_source_cfg(sim_cfg(**{key: value}))


def test_shipped_config_is_valid():
    cfg = sim_cfg()
    check_source_cfg(cfg)
    assert cfg.kind == "sim" and cfg.root is None and cfg.robot_hz == 1000 and cfg.camera_hz == 100
    assert list(cfg.objects) == ["foam_ball", "red_bouncy", "pink_bouncy", "black_bouncy", "table_tennis"]


def test_env_reset_step_deterministic():
    env = PutInDrawerEnv(sim_cfg())
    try:
        runs = []
        for _ in range(2):
            obs = env.reset("glue_jar", 3)
            hold = obs.state.copy()
            hold[10:] = 0
            states, frames = [obs.state], [obs.images["overhead"]]
            for _ in range(5):
                obs, stages = env.step(hold)
                states.append(obs.state)
                frames.append(obs.images["gripper"])
            runs.append((np.array(states), np.array(frames)))
        np.testing.assert_array_equal(runs[0][0], runs[1][0])
        np.testing.assert_array_equal(runs[0][1], runs[1][1])
        assert obs.t == pytest.approx(0.05)
        assert obs.state.dtype == np.float32 and obs.state.shape == (15,)
        assert set(obs.images) == set(env.camera_names) == {"overhead", "gripper"}
        assert obs.images["overhead"].shape == (24, 32, 3)
        assert set(stages) == set(STAGES) and not any(stages.values())
        # holding the start pose keeps the arm still
        np.testing.assert_allclose(runs[0][0][-1, :4], runs[0][0][0, :4], atol=2e-3)
        lo, hi = env.joint_limits
        assert lo.shape == hi.shape == (5,) and np.all(lo < hi)
    finally:
        env.close()


def test_env_replaying_a_demo_completes_the_task(rig):
    """A perfect policy (the demo's own leader at the camera rate) succeeds in the env."""
    r = rig.run("table_tennis", 2, render=False)
    assert r.success
    env = PutInDrawerEnv(sim_cfg())
    try:
        env.reset("table_tennis", 2)
        for i in range(1, (len(r.robot_t) - 1) // 10 + 1):
            _, stages = env.step(r.leader[10 * i])
        assert all(stages.values()), stages
    finally:
        env.close()
