"""A reference ROS 2 node for a leader/follower rig served by ``dabi-serve`` (docs/real_robot.md).

Run it on the rig computer, in a ROS 2 environment (rclpy and sensor_msgs come with ROS 2, not
from PyPI) where dabi-exp is installed::

    python examples/ros2_policy_node.py --server tcp://policy-host:5555 \
        --follower /follower/joint_states --leader-ref /leader/reference \
        --camera overhead=/cam/overhead/image_raw --camera gripper=/cam/gripper/image_raw \
        --record trials/

It keeps the follower's latest JointState and each camera's latest Image, and at the camera rate
hands them to RobotLoop (the watchdog, the limits and the hold live there, tested without ROS in
tests/test_deploy_client.py), then publishes the command as the leader reference. A trial starts
with the `/dabi/start` topic (std_msgs/String, the trial's name) and ends with `/dabi/stop`;
with --record each trial is saved as a recording (dabi-view opens it).
"""

from __future__ import annotations

import argparse

import rclpy
from rclpy.node import Node
from sensor_msgs.msg import Image, JointState
from std_msgs.msg import String

from dabi_exp.deploy.client import PolicyClient
from dabi_exp.deploy.limits import CommandLimits
from dabi_exp.deploy.robot_loop import LoopSettings, RobotLoop
from dabi_exp.deploy.ros2_messages import (
    frame_from_image,
    joint_state_fields,
    stamp_seconds,
    state_from_joint_state,
)
from dabi_exp.deploy.trial_recording import TrialRecorder

JOINTS = ["j0", "j1", "j2", "j3", "gripper"]  # the recordings' joint order (input.joints of dabi-convert)


class PolicyNode(Node):
    def __init__(self, args) -> None:
        super().__init__("dabi_policy")
        self.client = PolicyClient(args.server, timeout_s=0.010)
        self.spec, _ = self.client.hello(timeout_s=5.0)
        limits = CommandLimits.from_cfg({"max_angle_step": args.max_angle_step, "max_velocity": args.max_velocity,
                                         "max_torque": args.max_torque}, key="node limits")
        self.loop = RobotLoop(self.client, self.spec, LoopSettings(answer_timeout_s=self.spec.period_s), limits,
                              session=args.session)
        self.record_dir = args.record
        if self.record_dir:
            self.loop.recorder = TrialRecorder(self.spec.camera_names, self.spec.camera_hz)
        self.state = None  # (stamp s, float32[15])
        self.frames: dict = {}
        self.trial: str | None = None
        self.leader = self.create_publisher(JointState, args.leader_ref, 10)
        self.create_subscription(JointState, args.follower, self.on_follower, 10)
        cameras = dict(c.split("=", 1) for c in args.camera)
        for name in self.spec.camera_names:
            self.create_subscription(Image, cameras[name], lambda msg, n=name: self.on_image(n, msg), 10)
        self.create_subscription(String, "/dabi/start", self.on_start, 10)
        self.create_subscription(String, "/dabi/stop", self.on_stop, 10)
        self.create_timer(self.spec.period_s, self.on_period)

    def on_follower(self, msg: JointState) -> None:
        self.state = (stamp_seconds(msg.header.stamp.sec, msg.header.stamp.nanosec),
                      state_from_joint_state(msg.name, msg.position, msg.velocity, msg.effort, JOINTS))

    def on_image(self, name: str, msg: Image) -> None:
        self.frames[name] = (stamp_seconds(msg.header.stamp.sec, msg.header.stamp.nanosec),
                             frame_from_image(msg.height, msg.width, msg.encoding, msg.step, msg.data,
                                              self.spec.image_shape))

    def on_start(self, msg: String) -> None:
        self.trial = msg.data or "trial"
        self.loop.start()
        self.get_logger().info(f"trial {self.trial} started")

    def on_stop(self, msg: String) -> None:
        if self.trial is not None and self.record_dir and len(self.loop.recorder) >= 2:
            path = self.loop.recorder.save(self.record_dir, f"episode_{self.trial}", {"object": msg.data or "unknown",
                                                                                      "trial": self.trial}, "put_in_drawer")
            self.get_logger().info(f"trial {self.trial} recorded: {path}")
        self.trial = None

    def on_period(self) -> None:
        if self.trial is None or self.state is None or set(self.frames) != set(self.spec.camera_names):
            return
        decision = self.loop.tick(*self.state, dict(self.frames))
        ref = JointState()
        ref.header.stamp = self.get_clock().now().to_msg()
        fields = joint_state_fields(decision.command, JOINTS)
        ref.name, ref.position, ref.velocity, ref.effort = (fields[k] for k in ("name", "position", "velocity", "effort"))
        self.leader.publish(ref)
        if decision.kind == "abort":
            self.get_logger().error(f"trial {self.trial} aborted: {decision.reason}; the robot holds")
            self.trial = None


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--server", required=True)
    ap.add_argument("--follower", default="/follower/joint_states")
    ap.add_argument("--leader-ref", default="/leader/reference")
    ap.add_argument("--camera", action="append", default=[], help="NAME=TOPIC, one per camera the policy takes")
    ap.add_argument("--session", default="rig-1")
    ap.add_argument("--record", default=None, help="folder to save each trial as a recording")
    ap.add_argument("--max-angle-step", type=float, default=0.05)
    ap.add_argument("--max-velocity", type=float, default=3.0)
    ap.add_argument("--max-torque", type=float, default=2.0)
    args = ap.parse_args()
    rclpy.init()
    node = PolicyNode(args)
    try:
        rclpy.spin(node)
    finally:
        node.destroy_node()
        rclpy.shutdown()


if __name__ == "__main__":
    main()
