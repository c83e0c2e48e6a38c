"""The reference ROS 2 node (examples/ros2_policy_node.py) and its message mapping
(dabi_exp.deploy.ros2_messages). rclpy is not on PyPI, so the node runs here against stand-ins of
the few rclpy / sensor_msgs / std_msgs names it uses, over a real socket to a policy server: the
messages it receives become the observation RobotLoop sends, the command comes back as the leader
reference it publishes, and a trial is recorded as a recording that loads."""

import importlib.util
import sys
import types
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest
from test_deploy_client import ServerThread
from test_deploy_server import SPEC

from dabi_exp.deploy.ros2_messages import (
    frame_from_image,
    joint_state_fields,
    stamp_seconds,
    state_from_joint_state,
)
from dabi_exp.formats.recording import load_dataset

NODE = Path(__file__).resolve().parents[1] / "examples" / "ros2_policy_node.py"
JOINTS = ["j0", "j1", "j2", "j3", "gripper"]


def test_joint_states_map_to_the_recordings_order():
    names = ["gripper", "j3", "j2", "j1", "j0", "extra"]
    pos, vel, eff = np.arange(6.0), 10 + np.arange(6.0), 20 + np.arange(6.0)
    state = state_from_joint_state(names, pos, vel, eff, JOINTS)
    assert state.dtype == np.float32 and state.tolist() == [4, 3, 2, 1, 0, 14, 13, 12, 11, 10, 24, 23, 22, 21, 20]
    with pytest.raises(ValueError, match=r"joints \['gripper'\] missing"):
        state_from_joint_state(names[1:], pos[1:], vel[1:], eff[1:], JOINTS)
    with pytest.raises(ValueError, match="'effort' has 0 values for 6 joints"):
        state_from_joint_state(names, pos, vel, [], JOINTS)
    fields = joint_state_fields(np.arange(15, dtype=np.float32), JOINTS)
    assert fields["name"] == JOINTS and fields["velocity"] == [5, 6, 7, 8, 9] and fields["effort"][-1] == 14
    with pytest.raises(ValueError, match="expected \\[15\\]"):
        joint_state_fields(np.zeros(12), JOINTS)
    assert stamp_seconds(3, 250_000_000) == 3.25


def test_images_become_rgb_frames_at_the_policy_size():
    rgb = np.random.default_rng(0).integers(0, 255, (8, 12, 3), dtype=np.uint8)
    padded = np.zeros((8, 40), np.uint8)  # a row step wider than the pixels
    padded[:, :36] = rgb.reshape(8, 36)
    assert np.array_equal(frame_from_image(8, 12, "rgb8", 40, padded.tobytes(), (8, 12)), rgb)
    assert np.array_equal(frame_from_image(8, 12, "bgr8", 36, rgb[..., ::-1].tobytes(), (8, 12)), rgb)
    mono = frame_from_image(8, 12, "mono8", 12, rgb[..., 0].tobytes(), (8, 12))
    assert mono.shape == (8, 12, 3) and np.array_equal(mono[..., 2], rgb[..., 0])
    with pytest.raises(ValueError, match="encoding 'yuv422'"):
        frame_from_image(8, 12, "yuv422", 24, bytes(192), (8, 12))
    with pytest.raises(ValueError, match="the policy takes 8x12"):
        frame_from_image(16, 24, "rgb8", 72, bytes(16 * 72), (8, 12))
    with pytest.raises(ValueError, match="needs 288 bytes"):
        frame_from_image(8, 12, "rgb8", 36, bytes(100), (8, 12))


# -- the node itself, on stand-ins of rclpy -------------------------------------------------------
class _Node:
    def __init__(self, name):
        self.published, self.subscriptions, self.timers, self.logs = [], {}, [], []

    def create_publisher(self, msg_type, topic, depth):
        node = self
        return SimpleNamespace(topic=topic, publish=lambda msg: node.published.append((topic, msg)))

    def create_subscription(self, msg_type, topic, callback, depth):
        self.subscriptions[topic] = callback

    def create_timer(self, period, callback):
        self.timers.append((period, callback))

    def get_logger(self):
        return SimpleNamespace(info=self.logs.append, error=self.logs.append)

    def get_clock(self):
        return SimpleNamespace(now=lambda: SimpleNamespace(to_msg=lambda: "now"))


def _msg(**fields):
    return SimpleNamespace(**fields)


def _header(t):
    return _msg(stamp=_msg(sec=int(t), nanosec=round((t - int(t)) * 1e9)))


@pytest.fixture
def node_module(monkeypatch):
    class JointState:
        def __init__(self):
            self.header = _msg(stamp=None)
            self.name, self.position, self.velocity, self.effort = [], [], [], []

    stand_ins = {"rclpy": types.ModuleType("rclpy"), "rclpy.node": types.ModuleType("rclpy.node"),
                 "sensor_msgs": types.ModuleType("sensor_msgs"), "sensor_msgs.msg": types.ModuleType("sensor_msgs.msg"),
                 "std_msgs": types.ModuleType("std_msgs"), "std_msgs.msg": types.ModuleType("std_msgs.msg")}
    stand_ins["rclpy.node"].Node = _Node
    stand_ins["sensor_msgs.msg"].JointState = JointState
    stand_ins["sensor_msgs.msg"].Image = object
    stand_ins["std_msgs.msg"].String = object
    for name, module in stand_ins.items():
        monkeypatch.setitem(sys.modules, name, module)
    spec = importlib.util.spec_from_file_location("ros2_policy_node", NODE)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_the_node_serves_a_trial_through_the_client_and_records_it(node_module, tmp_path):
    server = ServerThread()
    try:
        args = SimpleNamespace(server=server.endpoint, follower="/f", leader_ref="/l", session="rig-test",
                               camera=["overhead=/cam/o", "gripper=/cam/g"], record=str(tmp_path / "trials"),
                               max_angle_step=10.0, max_velocity=100.0, max_torque=100.0)
        node = node_module.PolicyNode(args)
        assert set(node.subscriptions) == {"/f", "/cam/o", "/cam/g", "/dabi/start", "/dabi/stop"}
        (period, on_period), = node.timers
        assert period == pytest.approx(SPEC.period_s)
        on_period()  # no trial yet: nothing sent, nothing published
        assert node.published == []
        node.subscriptions["/dabi/start"](_msg(data="0007"))
        h, w = SPEC.image_shape
        for k in range(4):
            t = k * SPEC.period_s
            node.subscriptions["/f"](_msg(header=_header(t), name=JOINTS, position=[0.01 * k] * 5,
                                          velocity=[0.0] * 5, effort=[0.1] * 5))
            for topic in ("/cam/o", "/cam/g"):
                node.subscriptions[topic](_msg(header=_header(t), height=h, width=w, encoding="rgb8", step=3 * w,
                                               data=bytes([40 + k]) * (3 * w * h)))
            on_period()
        assert [topic for topic, _ in node.published] == ["/l"] * 4
        sent = node.published[-1][1]
        assert sent.name == JOINTS and len(sent.position) == 5 and len(sent.effort) == 5
        assert node.loop.log.commands == 4
        node.subscriptions["/dabi/stop"](_msg(data="foam_ball"))
        node.client.close()
    finally:
        server.stop()
    (ep,) = load_dataset(tmp_path / "trials")
    assert ep.path.name == "episode_0007" and ep.meta["object"] == "foam_ball" and len(ep.robot_t) == 4
    assert ep.follower[3, 0] == pytest.approx(0.03) and ep.cameras["gripper"].frames[2].max() == 42
    np.testing.assert_allclose(ep.leader[3, :5], sent.position, rtol=1e-6)
