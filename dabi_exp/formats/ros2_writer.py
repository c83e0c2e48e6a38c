"""Write an :class:`~dabi_exp.formats.recording.Episode` as a rosbag2 with rosbags' own ``Writer``.

What a bilateral rig would log: two ``sensor_msgs/JointState`` topics (leader, follower) at the
robot rate and one image topic per camera at its own rate, header stamps on a wall clock that
starts at ``epoch_s``. Tests and benchmarks use it to make bags without ROS.
"""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np

from dabi_exp.formats.ros2 import COMPRESSED_IMAGE, IMAGE, JOINT_STATE
from dabi_exp.formats.recording import N_JOINTS, Episode

DEFAULT_JOINTS = ("joint1", "joint2", "joint3", "joint4", "gripper")


def _time(types, t_ns: int):
    return types["builtin_interfaces/msg/Time"](sec=int(t_ns // 1_000_000_000),
                                                 nanosec=int(t_ns % 1_000_000_000))


def write_episode_bag(episode: Episode, path: str | Path, storage: str = "mcap",
                      image: str = "jpeg", epoch_s: float = 1.7e9,
                      leader_topic: str = "/leader/joint_states",
                      follower_topic: str = "/follower/joint_states",
                      camera_topics: dict[str, str] | None = None,
                      joints=DEFAULT_JOINTS, log_delay_s: float = 0.002,
                      shift_stamp: tuple[str, int, float] | None = None) -> Path:
    """Write ``episode`` to the new bag ``path``; ``image`` is jpeg|png (CompressedImage) or
    rgb8|bgr8|mono8 (Image). Messages are logged ``log_delay_s`` after their header stamp.

    ``shift_stamp=(topic, i, seconds)`` moves the header stamp of that topic's ``i``-th message
    (not its log time), to make bags whose stamps go backwards."""
    from rosbags.rosbag2 import StoragePlugin, Writer
    from rosbags.typesys import Stores, get_typestore

    store = get_typestore(Stores.ROS2_HUMBLE)
    types = store.types
    plugin = {"mcap": StoragePlugin.MCAP, "sqlite3": StoragePlugin.SQLITE3}[storage]
    camera_topics = camera_topics or {n: f"/{n}/image_raw" + ("/compressed" if image in ("jpeg", "png") else "")
                                      for n in episode.cameras}
    joints = list(joints)
    assert len(joints) == N_JOINTS
    epoch_ns = int(round(epoch_s * 1e9))
    delay_ns = int(round(log_delay_s * 1e9))
    Header = types["std_msgs/msg/Header"]
    JointState = types[JOINT_STATE]
    messages = []  # (log time ns, topic, message)
    for topic, rows in ((leader_topic, episode.leader), (follower_topic, episode.follower)):
        rows = np.asarray(rows, dtype=np.float64)
        for t, row in zip(episode.robot_t, rows):
            t_ns = epoch_ns + int(round(t * 1e9))
            msg = JointState(header=Header(stamp=_time(types, t_ns), frame_id=""), name=joints,
                             position=row[:N_JOINTS].copy(), velocity=row[N_JOINTS:2 * N_JOINTS].copy(),
                             effort=row[2 * N_JOINTS:].copy())
            messages.append((t_ns + delay_ns, topic, JOINT_STATE, msg))
    for name, cam in episode.cameras.items():
        topic = camera_topics[name]
        frames = np.asarray(cam.frames)
        for t, rgb in zip(cam.t, frames):
            t_ns = epoch_ns + int(round(t * 1e9))
            header = Header(stamp=_time(types, t_ns), frame_id=name)
            if image in ("jpeg", "png"):
                ext = ".jpg" if image == "jpeg" else ".png"
                ok, buf = cv2.imencode(ext, cv2.cvtColor(rgb, cv2.COLOR_RGB2BGR))
                assert ok
                msg = types[COMPRESSED_IMAGE](header=header, format=image, data=buf.ravel())
                messages.append((t_ns + delay_ns, topic, COMPRESSED_IMAGE, msg))
            else:
                if image == "rgb8":
                    pix = rgb
                elif image == "bgr8":
                    pix = rgb[..., ::-1]
                elif image == "mono8":
                    pix = cv2.cvtColor(rgb, cv2.COLOR_RGB2GRAY)[..., None]
                else:
                    raise ValueError(f"image must be jpeg, png, rgb8, bgr8 or mono8, got {image!r}")
                h, w, c = pix.shape
                msg = types[IMAGE](header=header, height=h, width=w, encoding=image, is_bigendian=0,
                                   step=w * c, data=np.ascontiguousarray(pix).ravel())
                messages.append((t_ns + delay_ns, topic, IMAGE, msg))
    if shift_stamp is not None:
        topic, index, seconds = shift_stamp
        msg = [m for m in messages if m[1] == topic][index][3]
        t_ns = int(msg.header.stamp.sec) * 1_000_000_000 + int(msg.header.stamp.nanosec)
        msg.header.stamp = _time(types, t_ns + int(round(seconds * 1e9)))
    messages.sort(key=lambda m: m[0])
    image_type = COMPRESSED_IMAGE if image in ("jpeg", "png") else IMAGE
    topics = {leader_topic: JOINT_STATE, follower_topic: JOINT_STATE}
    topics.update({camera_topics[n]: image_type for n in episode.cameras})
    with Writer(Path(path), version=9, storage_plugin=plugin) as writer:
        # every topic gets a connection, even one without messages (a camera that sent nothing)
        conns = {topic: writer.add_connection(topic, msgtype, typestore=store)
                 for topic, msgtype in topics.items()}
        for log_ns, topic, msgtype, msg in messages:
            writer.write(conns[topic], log_ns, store.serialize_cdr(msg, msgtype))
    return Path(path)
