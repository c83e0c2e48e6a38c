"""The per-trial miss log: where a Put-in-Drawer trial was lost and why, from a real rollout."""

import numpy as np
import pytest

from dabi_exp.tasks.put_in_drawer.miss_log import close_command_index, grip_forces


def test_close_command_needs_an_open_first():
    ref = np.array([0.0, 0.0, 1.0, 1.0, 0.2, 0.1, 1.0, 0.0])
    assert close_command_index(ref, 0, 0.5) == 4
    assert close_command_index(ref, 5, 0.5) == 7
    assert close_command_index(np.zeros(5), 0, 0.5) is None
    assert close_command_index(np.ones(5), 0, 0.5) is None  # opened, never closed


def test_grip_forces_average_the_window_after_the_close():
    f = np.arange(200, dtype=float)
    out = grip_forces(10, f, -f, hz=100.0)  # window 0.3-0.8 s: samples 40..89
    assert out == {"follower_n": pytest.approx(64.5), "leader_n": pytest.approx(-64.5)}
    assert grip_forces(None, f, f, 100.0) is None
    assert grip_forces(190, f, f, 100.0) is None


@pytest.fixture(scope="module")
def demo_and_cfg():
    pytest.importorskip("pybullet")
    from test_sim_common import sim_cfg

    from dabi_exp.tasks.put_in_drawer.teleop import Teleop

    cfg = sim_cfg()
    rig = Teleop(cfg)
    try:
        demo = rig.run("foam_ball", 3, render=False)
    finally:
        rig.close()
    assert demo.success
    return demo, cfg


class LeaderReplay:
    """The demo's leader at camera rate, one action a step (a blind replay)."""

    camera_names: list[str] = []
    chunk_size = 1

    def __init__(self, leader, ratio, shift=None):
        self.actions = np.asarray(leader[::ratio][1:], np.float32).copy()
        if shift is not None:
            self.actions[:, :4] += shift
        self.step = 0

    def __call__(self, images, state):
        a = self.actions[min(self.step, len(self.actions) - 1)]
        self.step += 1
        return a[None]


def _replay(cfg, demo, force_channel=True, shift=None):
    from dabi_exp.evaluation.rollout import run_trial
    from dabi_exp.tasks.put_in_drawer.env import PutInDrawerEnv

    env = PutInDrawerEnv(cfg, render=False)
    env.force_channel = force_channel
    try:
        ratio = env.ratio
        out = run_trial(env, LeaderReplay(demo.leader, ratio, shift), None, "foam_ball", 3, max_steps=2000)
    finally:
        env.close()
    return out.as_json()


def test_a_replayed_demo_logs_its_grasp_and_handle(demo_and_cfg):
    demo, cfg = demo_and_cfg
    rec = _replay(cfg, demo)
    log = rec["miss_log"]
    assert all(rec["stages"].values()) and log["lost_at"] is None and log["cause"] is None
    assert log["handle"]["closest_tool_hook_m"] < 0.01
    grasp = log["grasp"]
    assert grasp["closed"] and grasp["xy_error_m"] < grasp["object_radius_m"]
    assert grasp["object_moved_m"] < 0.01 and grasp["fingers_on_object"] >= 1
    assert grasp["grip_force"]["follower_n"] != 0.0
    assert log["first_touch"]["finger"] in ("finger_l", "finger_r", "both")


def test_an_arm_offset_is_lost_and_the_log_says_where(demo_and_cfg):
    demo, cfg = demo_and_cfg
    # the base joint turned 0.15 rad: the wide handle still opens, the grasp closes beside the ball
    rec = _replay(cfg, demo, shift=np.array([0.15, 0.0, 0.0, 0.0], np.float32))
    log = rec["miss_log"]
    assert rec["stages"]["open"] and not rec["stages"]["pick"]
    assert log["lost_at"] == "pick" and log["cause"] == "closed_off_target"
    assert log["grasp"]["xy_error_m"] > log["grasp"]["object_radius_m"]
    assert log["handle"]["closest_tool_hook_m"] > 0.01
