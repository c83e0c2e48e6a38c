"""Bilateral control: tracking in free motion, action-reaction in contact, observers."""

import numpy as np
import pytest

pytest.importorskip("pybullet")


from test_sim_common import sim_cfg

from dabi_exp.source.sim.control import ControlParams, JointObserver, bilateral_refs
from dabi_exp.source.sim.motion import ik_down
from dabi_exp.source.sim.demos import force_ratio, tracking_error
from dabi_exp.tasks.put_in_drawer.teleop import Teleop


@pytest.fixture(scope="module")
def rig():
    r = Teleop(sim_cfg())
    yield r
    r.close()


def pd_hand(rig, target, omega=20.0):
    kp = rig.hand_inertia * omega**2
    kd = rig.hand_inertia * 2 * omega

    def hand(t, th, om):
        return kp * (target - th) - kd * om

    return hand


def test_free_motion_tracking(rig):
    start = np.append(ik_down((0.14, 0.0, 0.12)), -0.008)
    target = np.append(ik_down((0.16, -0.08, 0.09)), 0.01)
    r = rig.run("foam_ball", 0, render=False, max_seconds=1.0, hand=pd_hand(rig, target), start=start)
    assert tracking_error(r.leader, r.follower) < 0.01
    # the pair got there (operator moved both arms)
    np.testing.assert_allclose(r.follower[-1, :4], target[:4], atol=0.03)
    np.testing.assert_allclose(r.leader[-1, :4], target[:4], atol=0.03)


def test_action_reaction_against_shut_drawer(rig):
    g = rig.scene.geom
    hook_x = g.front_x - g.panel_thick - g.handle_gap / 2
    z = g.handle_z - 0.012
    start = np.append(ik_down((hook_x - 0.004, 0.0, z)), -0.008)
    target = np.append(ik_down((hook_x + 0.02, 0.0, z)), -0.008)  # 2 cm into the drawer's panel
    r = rig.run("foam_ball", 0, render=False, max_seconds=1.5, hand=pd_hand(rig, target), start=start)
    assert rig.scene.drawer_q() < 1e-3  # the drawer is at its stop: the follower is blocked
    tl, tf = r.leader[-500:, 10:14], r.follower[-500:, 10:14]
    assert np.abs(tf).max() > 0.05  # the follower pushes the drawer noticeably (N m)
    assert force_ratio(r.leader[-500:], r.follower[-500:], slice(0, 4)) < 0.1  # τ_l ≈ −τ_f
    assert float(np.sum(tl * tf)) < 0  # opposite signs: the leader feels the drawer
    # the blocked pair stays together (positions agree) although the hand's target is 2 cm further
    assert tracking_error(r.leader[-500:], r.follower[-500:]) < 0.01
    assert np.abs(r.leader[-1, :4] - target[:4]).max() > 0.02


def test_scripted_demo_start_is_bilateral(rig):
    r = rig.run("red_bouncy", 1, render=False, max_seconds=4.0)  # approach + pull the drawer
    assert tracking_error(r.leader, r.follower) < 0.05
    assert force_ratio(r.leader, r.follower) < 0.5
    assert rig.scene.drawer_q() > 0.05  # pulling moved the drawer


def test_observer_estimates_constant_load():
    cfg = sim_cfg()
    prm = ControlParams.from_cfg(cfg.control, 1000)
    obs = JointObserver(prm, np.zeros(5))
    # joint at rest under a motor torque balancing an external load of 0.3: τ_dis -> 0.3
    for _ in range(200):
        obs.update(np.zeros(5), np.full(5, 0.3), np.zeros(5))
    np.testing.assert_allclose(obs.tau_dis, 0.3, rtol=1e-3)
    np.testing.assert_allclose(obs.tau_res, 0.3, rtol=1e-3)


def test_four_channel_law_symmetry():
    prm = ControlParams.from_cfg(sim_cfg().control, 1000)
    th_l, th_f = np.full(5, 0.1), np.zeros(5)
    rl, rf = bilateral_refs(prm, th_l, np.zeros(5), np.zeros(5), th_f, np.zeros(5), np.zeros(5))
    np.testing.assert_allclose(rl, -rf)  # position channel: differential mode only
    rl, rf = bilateral_refs(prm, th_l, 0, np.ones(5), th_l, 0, np.ones(5))
    np.testing.assert_allclose(rl, rf)  # force channel: common mode only
    assert np.all(rl < 0)


def test_bad_cutoff_rejected():
    cfg = sim_cfg()
    cfg.control.dob_cutoff = 5000.0
    with pytest.raises(ValueError, match="dob_cutoff"):
        ControlParams.from_cfg(cfg.control, 1000)


def test_encoder_quantises_arm_angles_only():
    from dabi_exp.source.sim.control import encoder

    q = 2 * np.pi / 4096
    out = encoder(np.array([0.4 * q, 1.6 * q, -2.4 * q, 10.0, 0.0123]), 4096)
    np.testing.assert_allclose(out[:3], [0, 2 * q, -2 * q])
    assert out[4] == 0.0123  # the gripper's travel is not an encoder count
    np.testing.assert_array_equal(encoder(np.arange(5.0), 0), np.arange(5.0))
