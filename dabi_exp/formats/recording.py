"""Multi-rate recordings on disk (docs/design.md §3, a contract).

One directory per dataset, one sub-directory per episode; real and simulated recordings share the
format so both meet at :func:`load_dataset`::

    <dataset>/dataset.yaml                 format, robot_hz, cameras {name: hz}, joints, task
    <dataset>/episode_0000/meta.yaml       object, trained, source (+ free-form fields)
    <dataset>/episode_0000/robot.csv       t + leader/follower angle, velocity, torque x 5 joints
    <dataset>/episode_0000/cameras/<name>/timestamps.csv   frame, t   (robot clock)
    <dataset>/episode_0000/cameras/<name>/000000.png ...   or a single video.mp4

Loading validates everything and raises :class:`RecordingError` naming the file and the problem.
Decoded frames go through :mod:`dabi_exp.formats.frame_cache` (a uint8 memmap beside the frames), so
training reads frames by index at memory speed.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import cv2
import numpy as np
import yaml

from dabi_exp.util.atomic_io import atomic_directory, atomic_write_text
from dabi_exp.formats.frame_cache import cached_frames, write_frame_cache

FORMAT = "dabi-recording/1"
JOINTS: tuple[str, ...] = ("j0", "j1", "j2", "j3", "gripper")
N_JOINTS = len(JOINTS)
STATE_DIM = 3 * N_JOINTS  # [angle x5, velocity x5, torque x5]
QUANTITIES: tuple[str, ...] = ("angle", "velocity", "torque")
SIDES: tuple[str, ...] = ("leader", "follower")
ROBOT_COLUMNS: tuple[str, ...] = ("t",) + tuple(
    f"{side}_{q}_{j}" for side in SIDES for q in QUANTITIES for j in range(N_JOINTS)
)
IMAGE_SUFFIXES: tuple[str, ...] = (".png", ".jpg", ".jpeg")
VIDEO_NAME = "video.mp4"
# A measured rate may differ this much (relative) from the declared one before it is an error;
# real cameras jitter by a few percent, a wrong declaration is off by a factor.
RATE_TOLERANCE = 0.1


class RecordingError(ValueError):
    """A recording on disk is missing, malformed or inconsistent; the message names the file."""


@dataclass
class CameraStream:
    """One camera: ``t`` float64[F] on the robot clock, ``frames`` uint8[F, H, W, 3] RGB."""

    t: np.ndarray
    frames: Any  # np.ndarray or np.memmap (read-only) of shape [F, H, W, 3]

    @property
    def image_shape(self) -> tuple[int, int]:
        return int(self.frames.shape[1]), int(self.frames.shape[2])


@dataclass
class Episode:
    """One demonstration: robot streams at ``robot_t`` and camera streams at their own rates."""

    robot_t: np.ndarray  # float64[T] seconds
    leader: np.ndarray  # float32[T, 15]
    follower: np.ndarray  # float32[T, 15]
    cameras: dict[str, CameraStream]
    meta: dict = field(default_factory=dict)
    path: Path | None = None

    @property
    def duration(self) -> float:
        return float(self.robot_t[-1] - self.robot_t[0])

    @property
    def name(self) -> str:
        return self.path.name if self.path is not None else str(self.meta.get("object", "episode"))


# --------------------------------------------------------------------------------------------
# Writing
# --------------------------------------------------------------------------------------------


def write_dataset_info(
    root: str | Path,
    robot_hz: float = 1000,
    cameras: dict[str, float] | None = None,
    joints: tuple[str, ...] | list[str] = JOINTS,
    task: str = "put_in_drawer",
    **extra: Any,
) -> Path:
    """Write ``<root>/dataset.yaml`` describing the streams of every episode in ``root``."""
    cameras = dict(cameras or {"overhead": 100, "gripper": 100})
    info = {
        "format": FORMAT,
        "robot_hz": float(robot_hz),
        "cameras": {str(k): float(v) for k, v in cameras.items()},
        "joints": list(joints),
        "task": task,
        **extra,
    }
    path = Path(root) / "dataset.yaml"
    atomic_write_text(path, yaml.safe_dump(info, sort_keys=False))
    return path


def plain_values(value: Any) -> Any:
    """numpy scalars/arrays and tuples -> plain YAML- and JSON-safe Python values."""
    if isinstance(value, dict):
        return {str(k): plain_values(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [plain_values(v) for v in value]
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, np.generic):
        return value.item()
    return value


def save_episode(episode: Episode, path: str | Path, image_format: str = "png") -> Path:
    """Write ``episode`` to the directory ``path`` in the §3 format, atomically.

    Everything is written into a sibling temp directory that is renamed into place at the end, so
    a crash never leaves a half-written episode; an existing episode at ``path`` is replaced. The
    decoded-frame cache is written too, so the first load needs no decoding.
    """
    path = Path(path)
    if image_format not in ("png", "jpg", "mp4"):
        raise ValueError(f"save_episode: image_format must be 'png', 'jpg' or 'mp4', got {image_format!r}")
    _check_arrays(episode, where=str(path))
    with atomic_directory(path, replace=True) as tmp:
        meta = plain_values(dict(episode.meta))
        (tmp / "meta.yaml").write_text(yaml.safe_dump(meta, sort_keys=False))
        table = np.column_stack(
            [episode.robot_t.astype(np.float64), episode.leader.astype(np.float64),
             episode.follower.astype(np.float64)]
        )
        # %.9g keeps float32 exact and t to the nanosecond for hour-long episodes.
        np.savetxt(tmp / "robot.csv", table, fmt="%.9g", delimiter=",",
                   header=",".join(ROBOT_COLUMNS), comments="")
        params = [cv2.IMWRITE_PNG_COMPRESSION, 1] if image_format == "png" else \
            [cv2.IMWRITE_JPEG_QUALITY, 95]
        for name, cam in episode.cameras.items():
            cam_dir = tmp / "cameras" / name
            cam_dir.mkdir(parents=True)
            n = len(cam.t)
            np.savetxt(cam_dir / "timestamps.csv", np.column_stack([np.arange(n), cam.t]),
                       fmt=["%d", "%.9g"], delimiter=",", header="frame,t", comments="")
            frames = np.asarray(cam.frames)
            if image_format == "mp4":  # one browser-playable H.264 video.mp4 (lossy; decoded on load)
                _write_camera_video(cam_dir / VIDEO_NAME, frames, cam.t, name)
                continue
            for i in range(n):
                ok = cv2.imwrite(str(cam_dir / f"{i:06d}.{image_format}"),
                                 cv2.cvtColor(frames[i], cv2.COLOR_RGB2BGR), params)
                if not ok:
                    raise OSError(f"could not write frame {i} of camera {name!r} under {cam_dir}")
            if image_format == "png":  # lossless: the in-memory frames are the decoded frames
                write_frame_cache(cam_dir, _frame_files(cam_dir, n, image_format), frames)
    return path


def _write_camera_video(path: Path, frames: np.ndarray, t: np.ndarray, name: str) -> None:
    from dabi_exp.formats.h264 import write_video

    if frames.shape[1] % 2 or frames.shape[2] % 2:
        raise ValueError(f"camera {name!r}: H.264 (yuv420p) needs even frame sizes, got "
                         f"{frames.shape[2]}x{frames.shape[1]}; use image_format='png'")
    fps = 1.0 / float(np.median(np.diff(t))) if len(t) > 1 else 30.0  # the timestamps stay exact
    write_video(path, frames, fps=fps, crf=18)


def _check_arrays(episode: Episode, where: str) -> None:
    t = np.asarray(episode.robot_t)
    for name in ("leader", "follower"):
        arr = np.asarray(getattr(episode, name))
        if arr.ndim != 2 or arr.shape != (len(t), STATE_DIM):
            raise RecordingError(f"{where}: {name} must have shape [{len(t)}, {STATE_DIM}], "
                                 f"got {list(arr.shape)}")
    for name, cam in episode.cameras.items():
        frames = cam.frames
        if len(frames) != len(cam.t) or frames.ndim != 4 or frames.shape[-1] != 3:
            raise RecordingError(f"{where}: camera {name!r} needs frames [F, H, W, 3] with "
                                 f"F = {len(cam.t)} timestamps, got {list(frames.shape)}")
        if frames.dtype != np.uint8:
            raise RecordingError(f"{where}: camera {name!r} frames must be uint8, got {frames.dtype}")


# --------------------------------------------------------------------------------------------
# Reading
# --------------------------------------------------------------------------------------------


def _read_yaml(path: Path) -> dict:
    if not path.is_file():
        raise RecordingError(f"{path}: file is missing")
    try:
        data = yaml.safe_load(path.read_text(encoding="utf-8"))
    except UnicodeDecodeError as e:
        raise RecordingError(f"{path}: not UTF-8 text ({e.reason} at byte {e.start})") from None
    except (yaml.YAMLError, RecursionError) as e:
        raise RecordingError(f"{path}: not valid YAML ({e})") from None
    if not isinstance(data, dict):
        raise RecordingError(f"{path}: expected a mapping at the top level, got {type(data).__name__}")
    return data


def load_dataset_info(root: str | Path) -> dict:
    """Read and check ``<root>/dataset.yaml``."""
    path = Path(root) / "dataset.yaml"
    info = _read_yaml(path)
    if info.get("format") != FORMAT:
        raise RecordingError(f"{path}: field 'format' must be {FORMAT!r}, got {info.get('format')!r}")
    for key in ("robot_hz", "cameras"):
        if key not in info:
            raise RecordingError(f"{path}: field {key!r} is missing")
    try:
        if isinstance(info["robot_hz"], bool):
            raise TypeError
        robot_hz = float(info["robot_hz"])
    except (TypeError, ValueError):
        raise RecordingError(f"{path}: field 'robot_hz' must be a number, got {info['robot_hz']!r}") from None
    if not np.isfinite(robot_hz) or robot_hz <= 0:
        raise RecordingError(f"{path}: field 'robot_hz' must be positive, got {robot_hz}")
    cams = info["cameras"]
    if not isinstance(cams, dict) or not cams:
        raise RecordingError(f"{path}: field 'cameras' must map camera names to rates in Hz")
    cameras = {}
    for name, hz in cams.items():
        if not isinstance(name, str) or not name or "/" in name or name.startswith("."):
            raise RecordingError(f"{path}: camera name {name!r} must be a plain directory name")
        try:
            if isinstance(hz, bool):
                raise TypeError
            hz = float(hz)
        except (TypeError, ValueError):
            raise RecordingError(f"{path}: cameras.{name} must be a rate in Hz, got {hz!r}") from None
        if not np.isfinite(hz) or hz <= 0:
            raise RecordingError(f"{path}: cameras.{name} must be positive, got {hz}")
        cameras[str(name)] = hz
    joints = info.get("joints", list(JOINTS))
    if not isinstance(joints, list) or len(joints) != N_JOINTS or \
            not all(isinstance(j, (str, int)) and not isinstance(j, bool) for j in joints):
        raise RecordingError(f"{path}: field 'joints' must list {N_JOINTS} joint names, got {joints!r}")
    joints = [str(j) for j in joints]
    return {**info, "robot_hz": robot_hz, "cameras": cameras, "joints": joints}


def _read_csv(path: Path, expected: tuple[str, ...]) -> tuple[np.ndarray, list[str]]:
    """Read a numeric CSV with a header, returning columns in ``expected`` order."""
    if not path.is_file():
        raise RecordingError(f"{path}: file is missing")
    try:
        with path.open(encoding="utf-8") as f:
            header = [h.strip() for h in f.readline().strip().split(",")]
    except UnicodeDecodeError as e:
        raise RecordingError(f"{path}: header is not UTF-8 text ({e.reason} at byte {e.start})") from None
    missing = [c for c in expected if c not in header]
    duplicate = sorted({c for c in header if header.count(c) > 1 and c in expected})
    if duplicate:
        raise RecordingError(f"{path}: column(s) {duplicate} appear more than once in the header")
    if missing:
        raise RecordingError(f"{path}: missing column(s) {missing} (header has {len(header)} columns)")
    try:
        data = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2, dtype=np.float64, encoding="utf-8")
    except ValueError as e:  # UnicodeDecodeError is a ValueError too
        raise RecordingError(f"{path}: unreadable numbers ({e})") from None
    if data.shape[0] == 0:
        raise RecordingError(f"{path}: no data rows")
    if data.shape[1] != len(header):
        raise RecordingError(f"{path}: rows have {data.shape[1]} values but the header names {len(header)}")
    data = data[:, [header.index(c) for c in expected]]
    bad = ~np.isfinite(data)
    if bad.any():
        row, col = np.argwhere(bad)[0]
        raise RecordingError(f"{path}: non-finite value (NaN/inf) in column {expected[col]!r}, "
                             f"data row {row + 1}")
    return data, header


def _check_times(path: Path, t: np.ndarray, hz: float, what: str) -> None:
    if len(t) < 2:
        raise RecordingError(f"{path}: {what} needs at least 2 samples, got {len(t)}")
    dt = np.diff(t)
    if np.any(dt <= 0):
        i = int(np.argmax(dt <= 0))
        raise RecordingError(f"{path}: timestamps are not strictly increasing at row {i + 2} "
                             f"(t = {t[i]:.6f} then {t[i + 1]:.6f})")
    measured = 1.0 / float(np.median(dt))
    if abs(measured - hz) > RATE_TOLERANCE * hz:
        raise RecordingError(f"{path}: {what} runs at {measured:.3g} Hz, far from the declared {hz:g} Hz "
                             f"(dataset.yaml)")


def _frame_files(cam_dir: Path, n: int, suffix: str | None = None) -> list[Path]:
    """The image file of each frame: ``%06d.<ext>`` for frame numbers 0..n-1."""
    files = []
    for i in range(n):
        candidates = [cam_dir / f"{i:06d}.{suffix}"] if suffix else \
            [cam_dir / f"{i:06d}{ext}" for ext in IMAGE_SUFFIXES]
        found = next((c for c in candidates if c.is_file()), None)
        if found is None:
            raise RecordingError(f"{cam_dir}: frame {i} is missing (expected {i:06d}.png or .jpg)")
        files.append(found)
    return files


def _decode_images(cam_dir: Path, files: list[Path]) -> np.ndarray:
    first = None
    out = None
    for i, f in enumerate(files):
        img = cv2.imread(str(f), cv2.IMREAD_COLOR)
        if img is None:
            raise RecordingError(f"{f}: unreadable image")
        if first is None:
            first = img.shape
            out = np.empty((len(files),) + img.shape, dtype=np.uint8)
        elif img.shape != first:
            raise RecordingError(f"{f}: frame is {img.shape[1]}x{img.shape[0]} but frame 0 of "
                                 f"{cam_dir} is {first[1]}x{first[0]}")
        cv2.cvtColor(img, cv2.COLOR_BGR2RGB, dst=out[i])
    return out


def _decode_video(video: Path, n_expected: int) -> np.ndarray:
    cap = cv2.VideoCapture(str(video))
    if not cap.isOpened():
        raise RecordingError(f"{video}: unreadable video")
    frames = []
    while True:
        ok, img = cap.read()
        if not ok:
            break
        if frames and img.shape != frames[0].shape:
            raise RecordingError(f"{video}: frame {len(frames)} changes size")
        frames.append(cv2.cvtColor(img, cv2.COLOR_BGR2RGB))
    cap.release()
    if not frames:
        raise RecordingError(f"{video}: no decodable frames")
    if len(frames) != n_expected:
        raise RecordingError(f"{video}: has {len(frames)} frames but timestamps.csv has {n_expected} rows")
    return np.stack(frames)


def _load_frames(cam_dir: Path, n: int) -> np.memmap:
    """Memory-map the decoded frames of one camera (decoded once, then read from the cache)."""
    video = cam_dir / VIDEO_NAME
    if video.is_file():
        return cached_frames(cam_dir, [video], n, lambda: _decode_video(video, n))
    present = sorted(p for p in cam_dir.iterdir() if p.suffix.lower() in IMAGE_SUFFIXES)
    if len(present) != n:
        raise RecordingError(f"{cam_dir}: {len(present)} frame files but timestamps.csv has {n} rows")
    files = _frame_files(cam_dir, n)
    return cached_frames(cam_dir, files, n, lambda: _decode_images(cam_dir, files))


def load_episode(path: str | Path, info: dict | None = None) -> Episode:
    """Load and validate one episode directory; ``info`` is the parent's dataset.yaml (read if None)."""
    path = Path(path)
    if not path.is_dir():
        raise RecordingError(f"{path}: episode directory is missing")
    info = info if info is not None else load_dataset_info(path.parent)
    meta = _read_yaml(path / "meta.yaml")
    if not isinstance(meta.get("object"), str):
        raise RecordingError(f"{path / 'meta.yaml'}: field 'object' (a name) is missing")

    robot_csv = path / "robot.csv"
    data, _ = _read_csv(robot_csv, ROBOT_COLUMNS)
    robot_t = np.ascontiguousarray(data[:, 0])
    _check_times(robot_csv, robot_t, info["robot_hz"], "the robot stream")
    # the streams are float32: a value finite in float64 (1e39) may not be
    too_big = np.abs(data[:, 1:]) > np.finfo(np.float32).max
    if too_big.any():
        row, col = np.argwhere(too_big)[0]
        raise RecordingError(f"{robot_csv}: value {data[row, col + 1]:g} in column {ROBOT_COLUMNS[col + 1]!r}, "
                             f"data row {row + 1}, overflows float32")
    leader = np.ascontiguousarray(data[:, 1:1 + STATE_DIM], dtype=np.float32)
    follower = np.ascontiguousarray(data[:, 1 + STATE_DIM:], dtype=np.float32)
    half_tick = 0.5 / info["robot_hz"]

    cameras: dict[str, CameraStream] = {}
    for name, hz in info["cameras"].items():
        cam_dir = path / "cameras" / name
        ts_csv = cam_dir / "timestamps.csv"
        if not cam_dir.is_dir():
            raise RecordingError(f"{cam_dir}: camera directory is missing (declared in dataset.yaml)")
        ts, _ = _read_csv(ts_csv, ("frame", "t"))
        t = np.ascontiguousarray(ts[:, 1])
        if robot_t[-1] - robot_t[0] < 1.0 / hz:
            raise RecordingError(f"{robot_csv}: the episode lasts {robot_t[-1] - robot_t[0]:.4f} s, "
                                 f"shorter than one period of camera {name!r} ({1.0 / hz:.4f} s)")
        _check_times(ts_csv, t, hz, f"camera {name!r}")
        frame_no = ts[:, 0]
        expected_no = np.arange(len(frame_no))
        if not np.array_equal(frame_no, expected_no):
            row = int(np.argmax(frame_no != expected_no))
            raise RecordingError(f"{ts_csv}: column 'frame' must number the frames 0, 1, 2, ... in order; "
                                 f"data row {row + 1} has {frame_no[row]:g}, expected {row}")
        if t[0] < robot_t[0] - half_tick or t[-1] > robot_t[-1] + half_tick:
            raise RecordingError(f"{ts_csv}: camera timestamps {t[0]:.4f}..{t[-1]:.4f} s fall outside "
                                 f"the robot time span {robot_t[0]:.4f}..{robot_t[-1]:.4f} s")
        frames = _load_frames(cam_dir, len(t))
        cameras[name] = CameraStream(t=t, frames=frames)
    return Episode(robot_t=robot_t, leader=leader, follower=follower, cameras=cameras,
                   meta=meta, path=path)


def episode_dirs(root: str | Path) -> list[Path]:
    root = Path(root)
    return sorted(p for p in root.iterdir() if p.is_dir() and p.name.startswith("episode_"))


def load_dataset(root: str | Path, progress: bool = False) -> list[Episode]:
    """Load every ``episode_*`` directory of a dataset, validating each (see :func:`load_episode`)."""
    root = Path(root)
    if not root.is_dir():
        raise RecordingError(f"{root}: dataset directory is missing")
    info = load_dataset_info(root)
    dirs = episode_dirs(root)
    if not dirs:
        raise RecordingError(f"{root}: no episode_* directories")
    if progress:
        from tqdm import tqdm

        dirs = tqdm(dirs, desc=f"loading {root.name}", unit="episode")
    episodes = [load_episode(d, info) for d in dirs]
    shapes = {(n, c.image_shape) for e in episodes for n, c in e.cameras.items()}
    by_cam: dict[str, set] = {}
    for n, s in shapes:
        by_cam.setdefault(n, set()).add(s)
    for n, s in by_cam.items():
        if len(s) > 1:
            raise RecordingError(f"{root}: camera {n!r} has different frame sizes across episodes: {sorted(s)}")
    return episodes
