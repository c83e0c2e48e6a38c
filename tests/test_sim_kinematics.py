"""Forward/inverse kinematics of the OpenMANIPULATOR-X-like arm against ROBOTIS's link offsets."""

import math

import numpy as np
import pytest

pytest.importorskip("pybullet")

from dabi_exp.source.sim import kinematics as K


def test_tool_point_at_zero_pose_matches_published_offsets():
    # x: 0.012 + 0.024 + 0.124 + 0.126; z: 0.017 + 0.0595 + 0.128
    np.testing.assert_allclose(K.forward_kinematics([0, 0, 0, 0]), [0.286, 0.0, 0.2045], atol=1e-12)


def test_tool_point_other_poses():
    # j1 = 90 deg: the arm points along +y, the base offset 0.012 stays on x.
    np.testing.assert_allclose(K.forward_kinematics([math.pi / 2, 0, 0, 0]), [0.012, 0.274, 0.2045], atol=1e-12)
    # j4 = 90 deg: tool hangs 0.126 below joint4 at (0.16, 0, 0.2045).
    np.testing.assert_allclose(K.forward_kinematics([0, 0, 0, math.pi / 2]), [0.160, 0, 0.2045 - 0.126], atol=1e-12)
    # j2 = 90 deg: upper arm (0.024, 0.128) rotates to (0.128, -0.024); forearm+tool hang down.
    expect = [0.012 + 0.128, 0, 0.0765 - 0.024 - 0.124 - 0.126]
    np.testing.assert_allclose(K.forward_kinematics([0, math.pi / 2, 0, 0]), expect, atol=1e-12)


def test_fk_matches_pybullet_urdf():
    import pybullet as p

    from dabi_exp.source.sim import arm as A

    c = p.connect(p.DIRECT)
    try:
        arm = p.loadURDF(A.arm_urdf_path(), useFixedBase=True, physicsClientId=c)
        rng = np.random.default_rng(0)
        for _ in range(5):
            q = rng.uniform(K.ARM_LOWER * 0.8, K.ARM_UPPER * 0.8)
            for j in range(4):
                p.resetJointState(arm, j, q[j], physicsClientId=c)
            pos = p.getLinkState(arm, A.TOOL_LINK, computeForwardKinematics=True, physicsClientId=c)[4]
            np.testing.assert_allclose(pos, K.forward_kinematics(q), atol=1e-5)
        # limits and masses as published
        lo = [p.getJointInfo(arm, j, physicsClientId=c)[8] for j in range(6)]
        np.testing.assert_allclose(lo[:4], K.ARM_LOWER)
        assert lo[4] == lo[5] == pytest.approx(-0.010)
        masses = [p.getDynamicsInfo(arm, j, physicsClientId=c)[0] for j in range(4)]
        np.testing.assert_allclose(masses, K.LINK_MASSES[1:])  # pybullet reports a fixed base as 0
        assert '<mass value="0.079"/>' in A.arm_urdf()
    finally:
        p.disconnect(c)


@pytest.mark.parametrize("target,pitch", [((0.18, 0.05, 0.03), math.pi / 2), ((0.12, 0.0, 0.04), math.pi / 2),
                                          ((0.2, -0.1, 0.1), 0.8), ((0.13, 0.15, 0.11), 1.2)])
def test_ik_round_trip(target, pitch):
    q = K.inverse_kinematics(target, pitch)
    np.testing.assert_allclose(K.forward_kinematics(q), target, atol=1e-9)
    assert K.tool_pitch(q) == pytest.approx(pitch)


def test_ik_unreachable_raises():
    with pytest.raises(ValueError):
        K.inverse_kinematics((0.6, 0, 0.1), math.pi / 2)


from hypothesis import given, settings
from hypothesis import strategies as st


@settings(max_examples=60, deadline=None)
@given(st.lists(st.floats(0.05, 0.95), min_size=4, max_size=4))
def test_ik_inverts_fk_wherever_it_answers(u):
    q = K.ARM_LOWER + np.array(u) * (K.ARM_UPPER - K.ARM_LOWER)
    target, pitch = K.forward_kinematics(q), K.tool_pitch(q)
    for elbow_up in (True, False):
        try:
            q2 = K.inverse_kinematics(target, pitch, elbow_up=elbow_up)
        except ValueError:
            continue
        np.testing.assert_allclose(K.forward_kinematics(q2), target, atol=1e-9)
        assert K.tool_pitch(q2) == pytest.approx(pitch)
