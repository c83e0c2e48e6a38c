"""What a ROS 2 node does with its messages, without rclpy (not on PyPI): ``sensor_msgs/JointState``
to the policy's 15-d state, ``sensor_msgs/Image`` to a frame, a stamp to seconds, and the leader
command back to JointState fields. The mapping is the one ``dabi-convert input=ros2`` applies to
recorded bags (position/velocity/effort -> angle/velocity/torque, joints in the configured order,
raw rgb8/bgr8/mono8 images), so the robot sends what the policy was trained on. The reference
node (``examples/ros2_policy_node.py``) only moves messages between these functions and
:class:`~dabi_exp.deploy.robot_loop.RobotLoop`.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from dabi_exp.formats.raw_image import RAW_ENCODINGS, raw_image_pixels


def stamp_seconds(sec: int, nanosec: int) -> float:
    """A ``builtin_interfaces/Time`` as seconds on the robot clock."""
    return int(sec) + int(nanosec) * 1e-9


def state_from_joint_state(names: Sequence[str], position, velocity, effort, joints: Sequence[str]) -> np.ndarray:
    """float32[3 * len(joints)]: angle, velocity, torque of ``joints`` in that order; ValueError
    naming a missing joint or a field without one value per joint."""
    names = list(names)
    missing = [j for j in joints if j not in names]
    if missing:
        raise ValueError(f"JointState: joints {missing} missing (message names {names}); set the node's joints")
    order = [names.index(j) for j in joints]
    parts = []
    for field, values in (("position", position), ("velocity", velocity), ("effort", effort)):
        values = np.asarray(values, dtype=np.float64)
        if values.shape != (len(names),):
            raise ValueError(f"JointState: '{field}' has {values.size} values for {len(names)} joints; "
                             "the policy needs position, velocity and effort of every joint")
        parts.append(values[order])
    return np.concatenate(parts).astype(np.float32)


def frame_from_image(height: int, width: int, encoding: str, step: int, data, size: tuple[int, int]) -> np.ndarray:
    """A raw ``sensor_msgs/Image`` -> uint8[H, W, 3] RGB; ValueError for an unsupported encoding, a
    short buffer, or a size other than the policy's ``size`` (H, W): send frames at the size the
    training recordings hold (the server refuses any other)."""
    h, w = int(height), int(width)
    if encoding in RAW_ENCODINGS and (h, w) != tuple(size):  # an unknown encoding is named first
        raise ValueError(f"Image: {h}x{w}, the policy takes {size[0]}x{size[1]}; publish the camera at the "
                         "recordings' size")
    try:
        img = raw_image_pixels(h, w, encoding, step, data)
    except ValueError as err:
        raise ValueError(f"Image: {err}") from None
    if encoding == "mono8":
        img = np.repeat(img, 3, axis=2)
    elif encoding == "bgr8":
        img = img[..., ::-1]
    return np.ascontiguousarray(img)


def joint_state_fields(command: np.ndarray, joints: Sequence[str]) -> dict:
    """The leader command float32[3 * n] -> ``name``, ``position``, ``velocity``, ``effort`` lists
    of a JointState reference for the leader side of the controller."""
    command = np.asarray(command, dtype=np.float64)
    n = len(joints)
    if command.shape != (3 * n,):
        raise ValueError(f"command has shape {list(command.shape)}, expected [{3 * n}] for joints {list(joints)}")
    return {"name": list(joints), "position": command[:n].tolist(), "velocity": command[n:2 * n].tolist(),
            "effort": command[2 * n:].tolist()}
