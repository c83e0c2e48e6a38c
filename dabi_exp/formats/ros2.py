"""rosbag2 (MCAP or sqlite3) -> dabi recording: one bag is one episode, native rates kept.

Read with ``rosbags`` (pure Python, no ROS install). The leader and follower arms are two
``sensor_msgs/JointState`` topics (position, velocity, effort -> angle, velocity, torque, picked by
joint name into ``input.joints`` order); each camera is a ``sensor_msgs/CompressedImage`` (JPEG or
PNG, written to disk byte for byte) or ``sensor_msgs/Image`` (rgb8/bgr8/mono8, written as PNG).

Nothing is resampled: the follower's stamps are the robot clock (each follower sample is one
control tick), each leader sample is the one with the nearest stamp (it must lie within half a
tick, else the bag has a gap), and frames keep their own stamps. Times start at 0 on the first
robot sample; frames outside the robot's span are cut off (and counted), never moved.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import yaml

from dabi_exp.tasks.seam import known_trained
from dabi_exp.formats.raw_image import raw_image_pixels
from dabi_exp.formats.recording import N_JOINTS, ROBOT_COLUMNS

JOINT_STATE = "sensor_msgs/msg/JointState"
COMPRESSED_IMAGE = "sensor_msgs/msg/CompressedImage"
IMAGE = "sensor_msgs/msg/Image"
BAG_FILE_SUFFIXES = (".mcap", ".db3")


class ConvertError(ValueError):
    """A conversion input is unusable; the message names the bag / topic / key at fault."""


@dataclass
class Ros2Options:
    """``input=ros2`` keys (conf/input/ros2.yaml documents each)."""

    path: Path
    leader_topic: str
    follower_topic: str
    cameras: dict[str, str]
    joints: list[str]
    leader_joints: list[str] | None = None
    follower_joints: list[str] | None = None
    stamp: str = "header"
    object: str | None = None
    trained: bool | None = None
    task: str = "put_in_drawer"

    @classmethod
    def from_cfg(cls, cfg) -> Ros2Options:
        def names(key, value):
            if value is None:
                return None
            value = [str(v) for v in value]
            if len(value) != N_JOINTS:
                raise ConvertError(f"input.{key} must list {N_JOINTS} joint names (the 15-vector's "
                                   f"order: 4 joints then the gripper), got {value}")
            return value

        if cfg.get("path") in (None, "", "???"):
            raise ConvertError("input.path is required: a rosbag2 directory, .mcap/.db3 file, "
                               "or a directory of bags")
        for key in ("leader_topic", "follower_topic"):
            if not cfg.get(key):
                raise ConvertError(f"input.{key} is required (a sensor_msgs/JointState topic)")
        if cfg.leader_topic == cfg.follower_topic:
            raise ConvertError(f"input.leader_topic and input.follower_topic are both {cfg.leader_topic}: "
                               f"the two arms must be two JointState topics")
        cameras = {str(k): str(v) for k, v in dict(cfg.get("cameras") or {}).items()}
        if not cameras:
            raise ConvertError("input.cameras must map at least one camera name to its image topic, "
                               "e.g. input.cameras.overhead=/overhead/image_raw/compressed")
        stamp = str(cfg.get("stamp", "header"))
        if stamp not in ("header", "log"):
            raise ConvertError(f"input.stamp must be 'header' (message header stamps) or 'log' "
                               f"(the bag's receive times), got {stamp!r}")
        trained = cfg.get("trained")
        if trained is not None and not isinstance(trained, bool):
            raise ConvertError(f"input.trained must be true, false or null, got {trained!r}")
        return cls(path=Path(str(cfg.path)), leader_topic=str(cfg.leader_topic),
                   follower_topic=str(cfg.follower_topic), cameras=cameras,
                   joints=names("joints", cfg.get("joints")),
                   leader_joints=names("leader_joints", cfg.get("leader_joints")),
                   follower_joints=names("follower_joints", cfg.get("follower_joints")),
                   stamp=stamp, object=cfg.get("object"), trained=trained,
                   task=str(cfg.get("task") or "put_in_drawer"))


@dataclass
class BagEpisode:
    """One bag's streams on the robot clock, frames still encoded (bytes + file suffix)."""

    bag: Path
    robot_t: np.ndarray  # float64[T], 0 at the first robot sample
    leader: np.ndarray  # float64[T, 15]
    follower: np.ndarray  # float64[T, 15]
    frame_t: dict[str, np.ndarray]
    frames: dict[str, list[tuple[bytes, str]]]
    meta: dict
    cut_frames: dict[str, int] = field(default_factory=dict)
    seconds: float = 0.0  # time taken to read it

    @property
    def robot_hz(self) -> float:
        return 1.0 / float(np.median(np.diff(self.robot_t)))

    def camera_hz(self, name: str) -> float:
        return 1.0 / float(np.median(np.diff(self.frame_t[name])))


# --------------------------------------------------------------------------------------------
# Finding bags
# --------------------------------------------------------------------------------------------


def is_bag(path: Path) -> bool:
    return (path.is_dir() and (path / "metadata.yaml").is_file()) or \
        (path.is_file() and path.suffix in BAG_FILE_SUFFIXES)


def find_bags(path: Path) -> list[Path]:
    """``path`` itself when it is a bag, else the bags directly inside it (sorted by name)."""
    if not path.exists():
        raise ConvertError(f"input.path {path}: no such file or directory")
    if is_bag(path):
        return [path]
    if path.is_dir():
        bags = sorted(p for p in path.iterdir() if not p.name.startswith(".") and is_bag(p))
        if bags:
            return bags
    raise ConvertError(f"input.path {path}: not a rosbag2 (a directory with metadata.yaml, or a "
                       f"{'/'.join(BAG_FILE_SUFFIXES)} file) and holds none")


def sidecar_meta(bag: Path) -> tuple[dict, Path | None]:
    """Per-bag metadata: ``<bag>.yaml`` beside the bag, or ``meta.yaml`` inside a bag directory."""
    stem = bag.with_suffix("") if bag.is_file() else bag
    for candidate in (stem.parent / f"{stem.name}.yaml", bag / "meta.yaml"):
        if candidate.is_file():
            try:
                data = yaml.safe_load(candidate.read_text()) or {}
            except yaml.YAMLError as e:
                raise ConvertError(f"{candidate}: not valid YAML ({e})") from None
            if not isinstance(data, dict):
                raise ConvertError(f"{candidate}: expected a mapping of meta fields (object, trained, ...)")
            return data, candidate
    return {}, None


def episode_meta(bag: Path, opts: Ros2Options) -> dict:
    side, side_path = sidecar_meta(bag)
    meta: dict = {"object": opts.object, "trained": opts.trained}
    meta.update(side)  # the per-bag sidecar is more specific than the config's defaults
    where = str(side_path) if side_path else "input.object"
    if not isinstance(meta.get("object"), str) or not meta["object"]:
        raise ConvertError(f"bag {bag}: no object name: set input.object=NAME or write it in a sidecar "
                           f"{bag.with_suffix('').name}.yaml beside the bag (object: NAME)")
    if meta.get("trained") is None:
        meta["trained"] = known_trained(opts.task, meta["object"])
        if meta["trained"] is None:
            raise ConvertError(f"bag {bag}: object {meta['object']!r} is not one of task {opts.task!r}'s, so "
                               f"whether it was trained is unknown: set input.trained or 'trained' in {where}")
    if not isinstance(meta["trained"], bool):
        raise ConvertError(f"bag {bag}: 'trained' must be true or false, got {meta['trained']!r} ({where})")
    meta["source"] = "real"
    meta["bag"] = bag.name
    meta["stamp"] = opts.stamp
    return meta


# --------------------------------------------------------------------------------------------
# Reading one bag
# --------------------------------------------------------------------------------------------


def _typestore():
    from rosbags.typesys import Stores, get_typestore

    # Used only for bags without embedded definitions; sensor_msgs is the same in every ROS 2 distro.
    return get_typestore(Stores.ROS2_HUMBLE)


def _stamp_ns(msg, log_ns: int, stamp: str) -> int:
    if stamp == "log":
        return int(log_ns)
    return int(msg.header.stamp.sec) * 1_000_000_000 + int(msg.header.stamp.nanosec)


class _JointTopic:
    """Collects one JointState topic as int64 ns stamps + [T, 15] rows in the configured order."""

    def __init__(self, bag: Path, topic: str, joints: list[str], stamp: str):
        self.bag, self.topic, self.joints, self.stamp = bag, topic, joints, stamp
        self.t: list[int] = []
        self.rows: list[np.ndarray] = []
        self._order: dict[tuple, np.ndarray] = {}

    def _index(self, names) -> np.ndarray:
        key = tuple(names)
        order = self._order.get(key)
        if order is None:
            missing = [j for j in self.joints if j not in key]
            if missing:
                raise ConvertError(f"bag {self.bag}: topic {self.topic}: joint names {list(key)} do not "
                                   f"match input.joints {self.joints} (missing {missing}); set "
                                   f"input.joints (or input.leader_joints / input.follower_joints)")
            order = np.array([key.index(j) for j in self.joints], dtype=np.int64)
            self._order[key] = order
        return order

    def add(self, msg, log_ns: int) -> None:
        t = _stamp_ns(msg, log_ns, self.stamp)
        if self.t and t <= self.t[-1]:
            raise ConvertError(
                f"bag {self.bag}: topic {self.topic}: {self.stamp} stamps go backwards (or repeat) at "
                f"message {len(self.t)}: {self.t[-1] * 1e-9:.9f} s then {t * 1e-9:.9f} s")
        order = self._index(msg.name)
        parts = []
        for fname in ("position", "velocity", "effort"):
            values = np.asarray(getattr(msg, fname), dtype=np.float64)
            if len(values) != len(msg.name):
                raise ConvertError(
                    f"bag {self.bag}: topic {self.topic}: message {len(self.t)} has {len(values)} "
                    f"'{fname}' values for {len(msg.name)} joints; dabi-exp needs position, velocity "
                    f"and effort of every joint")
            parts.append(values[order])
        self.t.append(t)
        self.rows.append(np.concatenate(parts))

    def arrays(self) -> tuple[np.ndarray, np.ndarray]:
        if len(self.t) < 2:
            raise ConvertError(f"bag {self.bag}: topic {self.topic} has {len(self.t)} message(s); "
                               f"a robot stream needs at least 2")
        return np.asarray(self.t, dtype=np.int64), np.stack(self.rows)


class _CameraTopic:
    def __init__(self, bag: Path, name: str, topic: str, stamp: str):
        self.bag, self.name, self.topic, self.stamp = bag, name, topic, stamp
        self.t: list[int] = []
        self.frames: list[tuple[bytes, str]] = []

    def add(self, msg, log_ns: int, msgtype: str) -> None:
        t = _stamp_ns(msg, log_ns, self.stamp)
        if self.t and t <= self.t[-1]:
            raise ConvertError(
                f"bag {self.bag}: camera {self.name!r} topic {self.topic}: {self.stamp} stamps go "
                f"backwards (or repeat) at frame {len(self.t)}: {self.t[-1] * 1e-9:.9f} s then "
                f"{t * 1e-9:.9f} s")
        self.frames.append(self._encoded(msg, msgtype))
        self.t.append(t)

    def _encoded(self, msg, msgtype: str) -> tuple[bytes, str]:
        where = f"bag {self.bag}: camera {self.name!r} topic {self.topic} frame {len(self.t)}"
        if msgtype == COMPRESSED_IMAGE:
            data = bytes(msg.data)
            # The magic bytes decide, not the free-form `format` string ("jpeg", "rgb8; jpeg
            # compressed bgr8", ...): a JPEG or PNG file decodes to the right colours either way.
            if data[:2] == b"\xff\xd8":
                return data, ".jpg"
            if data[:8] == b"\x89PNG\r\n\x1a\n":
                return data, ".png"
            raise ConvertError(f"{where}: CompressedImage format {msg.format!r} is neither JPEG nor PNG")
        import cv2

        enc = str(msg.encoding)
        try:
            img = raw_image_pixels(msg.height, msg.width, enc, msg.step, msg.data)
        except ValueError as err:
            raise ConvertError(f"{where}: raw Image: {err}") from None
        if enc == "rgb8":
            img = img[..., ::-1]  # PNG files via cv2 are written from BGR
        ok, png = cv2.imencode(".png", np.ascontiguousarray(img), [cv2.IMWRITE_PNG_COMPRESSION, 1])
        if not ok:
            raise ConvertError(f"{where}: could not encode the frame as PNG")
        return png.tobytes(), ".png"


def _match_leader(bag: Path, opts: Ros2Options, f_t: np.ndarray, l_t: np.ndarray) -> np.ndarray:
    """For each follower stamp, the index of the leader sample with the nearest stamp."""
    right = np.clip(np.searchsorted(l_t, f_t), 1, len(l_t) - 1)
    left = right - 1
    pick = np.where(np.abs(l_t[right] - f_t) < np.abs(f_t - l_t[left]), right, left)
    gap = np.abs(l_t[pick] - f_t)
    tick = float(np.median(np.diff(f_t)))
    bad = gap > 0.5 * tick
    if bad.any():
        i = int(np.argmax(bad))
        raise ConvertError(
            f"bag {bag}: topic {opts.leader_topic} has no sample within half a control tick "
            f"({0.5 * tick * 1e-9:.6f} s) of follower sample {i} on {opts.follower_topic} "
            f"(nearest is {gap[i] * 1e-9:.6f} s away): the leader stream has a gap or runs at "
            f"another rate; dabi-exp pairs, it does not resample")
    return pick


def read_bag(bag: Path, opts: Ros2Options) -> BagEpisode:
    """Read one bag into a :class:`BagEpisode`; :class:`ConvertError` names the topic at fault."""
    from rosbags.highlevel import AnyReader

    start = time.perf_counter()
    meta = episode_meta(bag, opts)
    leader_joints = opts.leader_joints or opts.joints
    follower_joints = opts.follower_joints or opts.joints
    if leader_joints is None or follower_joints is None:
        raise ConvertError("input.joints must list the 5 joint names in the 15-vector's order")
    leader = _JointTopic(bag, opts.leader_topic, leader_joints, opts.stamp)
    follower = _JointTopic(bag, opts.follower_topic, follower_joints, opts.stamp)
    cams = {name: _CameraTopic(bag, name, topic, opts.stamp) for name, topic in opts.cameras.items()}
    try:
        with AnyReader([bag], default_typestore=_typestore()) as reader:
            by_topic = {c.topic: c for c in reader.connections}
            wanted = {opts.leader_topic: JOINT_STATE, opts.follower_topic: JOINT_STATE}
            wanted.update({topic: None for topic in opts.cameras.values()})
            for topic, msgtype in wanted.items():
                if topic not in by_topic:
                    raise ConvertError(f"bag {bag}: topic {topic} is missing (the bag has "
                                       f"{sorted(by_topic)})")
                conn_type = by_topic[topic].msgtype
                allowed = (msgtype,) if msgtype else (COMPRESSED_IMAGE, IMAGE)
                if conn_type not in allowed:
                    raise ConvertError(f"bag {bag}: topic {topic} carries {conn_type}, expected "
                                       f"{' or '.join(allowed)}")
            sinks: dict[str, object] = {opts.leader_topic: leader, opts.follower_topic: follower}
            for cam in cams.values():
                sinks[cam.topic] = cam
            conns = [c for c in reader.connections if c.topic in sinks]
            for conn, log_ns, raw in reader.messages(connections=conns):
                msg = reader.deserialize(raw, conn.msgtype)
                sink = sinks[conn.topic]
                if isinstance(sink, _CameraTopic):
                    sink.add(msg, log_ns, conn.msgtype)
                else:
                    sink.add(msg, log_ns)
    except ConvertError:
        raise
    except Exception as e:  # noqa: BLE001 - rosbags raises several unrelated types for bad files
        raise ConvertError(f"bag {bag}: unreadable ({type(e).__name__}: {e})") from None

    f_t, f_rows = follower.arrays()
    l_t, l_rows = leader.arrays()
    # Keep the follower ticks that the leader stream covers: either arm may start a little first.
    half = 0.5 * float(np.median(np.diff(f_t)))
    keep = (f_t >= l_t[0] - half) & (f_t <= l_t[-1] + half)
    if keep.sum() < 2:
        raise ConvertError(f"bag {bag}: topics {opts.leader_topic} and {opts.follower_topic} do not "
                           f"overlap in time")
    f_t, f_rows = f_t[keep], f_rows[keep]
    l_rows = l_rows[_match_leader(bag, opts, f_t, l_t)]
    origin = int(f_t[0])
    robot_t = (f_t - origin).astype(np.float64) * 1e-9
    half_s = half * 1e-9

    frame_t, frames, cut = {}, {}, {}
    for name, cam in cams.items():
        if not cam.t:
            raise ConvertError(f"bag {bag}: camera {name!r} topic {cam.topic} has no frames")
        t = (np.asarray(cam.t, dtype=np.int64) - origin).astype(np.float64) * 1e-9
        inside = (t >= -half_s) & (t <= robot_t[-1] + half_s)
        if inside.sum() < 2:
            raise ConvertError(f"bag {bag}: camera {name!r} topic {cam.topic} has {int(inside.sum())} "
                               f"frame(s) within the robot's time span 0..{robot_t[-1]:.3f} s "
                               f"({len(t)} in the bag); at least 2 are needed")
        frame_t[name] = np.clip(t[inside], 0.0, robot_t[-1])  # within half a tick: rounding only
        frames[name] = [f for f, k in zip(cam.frames, inside) if k]
        cut[name] = int((~inside).sum())
    return BagEpisode(bag=bag, robot_t=robot_t, leader=l_rows, follower=f_rows, frame_t=frame_t,
                      frames=frames, meta=meta, cut_frames=cut, seconds=time.perf_counter() - start)


# --------------------------------------------------------------------------------------------
# Writing
# --------------------------------------------------------------------------------------------


def write_bag_episode(ep: BagEpisode, path: Path, video: bool = False) -> None:
    """Write ``ep`` as a §3 episode directory (inside a staging dataset: not atomic by itself);
    ``video``: each camera as one H.264 ``video.mp4`` instead of its JPEG/PNG files."""
    path.mkdir(parents=True)
    (path / "meta.yaml").write_text(yaml.safe_dump(ep.meta, sort_keys=False))
    table = np.column_stack([ep.robot_t, ep.leader, ep.follower])
    np.savetxt(path / "robot.csv", table, fmt="%.9g", delimiter=",", header=",".join(ROBOT_COLUMNS),
               comments="")
    for name, frames in ep.frames.items():
        cam_dir = path / "cameras" / name
        cam_dir.mkdir(parents=True)
        t = ep.frame_t[name]
        np.savetxt(cam_dir / "timestamps.csv", np.column_stack([np.arange(len(t)), t]),
                   fmt=["%d", "%.9g"], delimiter=",", header="frame,t", comments="")
        if video:
            _write_video(cam_dir, frames, t, ep.bag, name)
            continue
        for i, (data, suffix) in enumerate(frames):
            (cam_dir / f"{i:06d}{suffix}").write_bytes(data)


def _write_video(cam_dir: Path, frames: list[tuple[bytes, str]], t: np.ndarray, bag: Path, name: str) -> None:
    import cv2

    from dabi_exp.formats.h264 import H264Writer
    from dabi_exp.formats.recording import VIDEO_NAME

    with H264Writer(cam_dir / VIDEO_NAME, fps=1.0 / float(np.median(np.diff(t))), crf=18) as writer:
        for i, (data, _suffix) in enumerate(frames):
            bgr = cv2.imdecode(np.frombuffer(data, np.uint8), cv2.IMREAD_COLOR)
            if bgr is None:
                raise ConvertError(f"bag {bag}: camera {name!r} frame {i} does not decode")
            if i == 0 and (bgr.shape[0] % 2 or bgr.shape[1] % 2):
                raise ConvertError(f"bag {bag}: camera {name!r} is {bgr.shape[1]}x{bgr.shape[0]}; "
                                   f"output.video=true (H.264) needs even sizes")
            writer.write(cv2.cvtColor(bgr, cv2.COLOR_BGR2RGB))


def dataset_rates(episodes: list[BagEpisode], cameras: list[str]) -> tuple[float, dict[str, float]]:
    """Declared rates of the dataset: the median over bags of each stream's measured rate."""
    robot_hz = float(np.median([e.robot_hz for e in episodes]))
    cams = {n: float(np.median([e.camera_hz(n) for e in episodes])) for n in cameras}
    return round(robot_hz, 3), {n: round(hz, 3) for n, hz in cams.items()}


def describe(ep: BagEpisode) -> str:
    parts = [f"{ep.bag.name}: {len(ep.robot_t)} robot samples over {ep.robot_t[-1]:.3f} s "
             f"at {ep.robot_hz:.1f} Hz"]
    for name, t in ep.frame_t.items():
        cut = f" ({ep.cut_frames[name]} outside the robot span cut)" if ep.cut_frames.get(name) else ""
        parts.append(f"{name} {len(t)} frames at {ep.camera_hz(name):.2f} Hz{cut}")
    return ", ".join(parts) + f"; read in {ep.seconds:.2f} s"
