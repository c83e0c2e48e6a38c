"""dabi recording -> LeRobot v3.0 dataset at the cameras' nominal rate (pyarrow + PyAV, no lerobot package).

LeRobot keeps one whole-number fps per dataset, and real cameras run at their own measured rates
(100.239 and 99.831 Hz for a "100 Hz" pair). So the export is at the nominal rate ``output.fps``
(default: the whole number nearest the cameras' rates), refused only when a camera's rate is more
than ``output.fps_tolerance`` (relative) from it. Rows follow the first camera; every other camera
gives the frame nearest each row's (repeating or leaving out a frame where the rates differ, and
saying how many). LeRobot's ``timestamp`` is ``frame_index / fps``; each frame's native stamp is kept
in ``dabi.camera_time.<camera>``.

The augmenter chosen by ``export.augment`` decides which robot sample each frame is paired with:
every augmented copy of a demo becomes one LeRobot episode (``export.augment=dabi``: 5 demos -> 50
episodes). So that nothing of the 1 kHz data is lost, each frame also carries the R robot samples
around it (``observation.follower_window``, ``action.leader_window``: [R, 15], R = robot/camera
ratio, offsets ``-floor((R-1)/2) .. ceil((R-1)/2)`` from the sample nearest the frame; samples past
the recording's ends repeat the edge sample and are flagged in ``dabi.window_is_pad``).

Per frame: ``observation.state`` = follower at the copy's paired sample, ``action`` = leader at
that same sample (LeRobot's teleoperation convention: the leader's command at the time of the
observation); ``dabi.robot_time`` is the paired sample's native stamp.

Feature names follow LeRobot's conventions (its ``dataset_to_policy_features``): every non-video
key under ``observation`` or ``action`` is fed to the policy and normalized, so those are float32
only; bookkeeping (stamps in float64, the bool pad mask) lives under ``dabi.``, which LeRobot
loads but never feeds to a policy.

The camera frames are encoded once per demo (H.264, one mp4 per camera); the copies of a demo
are episodes over the same stretch of that video (their ``from_timestamp`` / ``to_timestamp``),
so a 10x augmented export costs no more video than the raw one.
"""

from __future__ import annotations

import json
import time
from pathlib import Path

import numpy as np

from dabi_exp.augment.base import Augmenter
from dabi_exp.augment.index_window import nearest_index
from dabi_exp.formats import lerobot_layout as L
from dabi_exp.formats.ros2 import ConvertError
from dabi_exp.formats.recording import (
    JOINTS,
    QUANTITIES,
    STATE_DIM,
    Episode,
    load_dataset,
    load_dataset_info,
    plain_values,
)


def _names(joints) -> list[str]:
    return [f"{q}.{j}" for q in QUANTITIES for j in joints]


def window_offsets(ratio: int) -> np.ndarray:
    n = ratio - 1
    return np.arange(-(n // 2), n - n // 2 + 1, dtype=np.int64)


def camera_rows(ep: Episode, cameras: list[str]) -> dict[str, np.ndarray]:
    """Frame index of each camera for each row of the export (rows follow the first camera)."""
    ref = ep.cameras[cameras[0]].t
    rows = {cameras[0]: np.arange(len(ref))}
    for name in cameras[1:]:
        rows[name] = nearest_index(ep.cameras[name].t, ref) if len(ep.cameras[name].t) > 1 else \
            np.zeros(len(ref), np.int64)
    return rows


def dataset_fps(rates: dict[str, float], out_cfg, where: Path) -> tuple[int, str]:
    """LeRobot's one fps for cameras measured at ``rates``, and the line that says how it was chosen.

    ``output.fps`` (a whole number: info.json's fps is an int), or by default the rig's nominal
    rate: the whole number nearest the median camera rate. Refused when a camera is more than
    ``output.fps_tolerance`` (relative) from it: LeRobot's timestamps (frame_index / fps) would
    drift from that camera's clock by more than that fraction of each episode.
    """
    tol = out_cfg.get("fps_tolerance", 0.01)
    if isinstance(tol, bool) or not isinstance(tol, (int, float)) or not tol >= 0:
        raise ConvertError(f"output.fps_tolerance must be a relative rate difference >= 0 (0.01 = 1 %), got {tol!r}")
    chosen = out_cfg.get("fps")
    if chosen is None:
        fps = int(round(float(np.median(list(rates.values())))))
        how = "the nominal rate nearest the cameras' (output.fps=null)"
    else:
        if isinstance(chosen, bool) or not isinstance(chosen, (int, float)) or chosen != int(chosen) or chosen <= 0:
            raise ConvertError(f"output.fps must be a positive whole number (LeRobot's info.json fps is an int), "
                               f"got {chosen!r}")
        fps = int(chosen)
        how = f"output.fps={fps}"
    if fps <= 0:
        raise ConvertError(f"output=lerobot: the cameras run at {rates} Hz ({where}); LeRobot needs fps >= 1")
    off = {n: (hz - fps) / fps for n, hz in rates.items()}
    far = {n: d for n, d in off.items() if abs(d) > tol}
    if far:
        n, d = max(far.items(), key=lambda kv: abs(kv[1]))
        raise ConvertError(f"output=lerobot: camera {n!r} runs at {rates[n]:g} Hz, {100 * d:+.2f} % from the dataset "
                           f"fps {fps} ({how}; {where}); LeRobot stores one fps per dataset and this is beyond "
                           f"output.fps_tolerance={tol:g}: raise output.fps_tolerance to accept the drift, or set "
                           f"output.fps")
    measured = ", ".join(f"{n} {hz:g} Hz ({100 * off[n]:+.2f} %)" for n, hz in rates.items())
    line = (f"output=lerobot: fps {fps}, {how}; cameras measured {measured}, within "
            f"output.fps_tolerance={tol:g}; LeRobot's timestamp is frame_index / {fps}, the native stamps are "
            f"in dabi.camera_time.<camera> and dabi.robot_time")
    return fps, line


def contiguous(valid: np.ndarray, where: str) -> tuple[int, int]:
    idx = np.flatnonzero(valid)
    if len(idx) == 0:
        return 0, 0
    if idx[-1] - idx[0] + 1 != len(idx):
        raise ConvertError(f"{where}: the copy drops frames inside the episode; a LeRobot episode must "
                           f"be one stretch of video frames")
    return int(idx[0]), int(idx[-1]) + 1


class _Columns:
    """Frame rows of the data parquet, gathered per file then written with pyarrow."""

    def __init__(self):
        self.cols: dict[str, list[np.ndarray]] = {}

    def add(self, **cols: np.ndarray) -> None:
        for k, v in cols.items():
            self.cols.setdefault(k, []).append(v)

    def table(self, features: dict):
        import pyarrow as pa

        arrays, fields = [], []
        for key, ft in features.items():
            if ft["dtype"] == "video":
                continue
            values = np.concatenate(self.cols[key])
            shape = ft["shape"]
            if shape == [1]:
                arr = pa.array(values.reshape(-1).astype(ft["dtype"]))
            else:
                flat = pa.array(np.ascontiguousarray(values.astype(ft["dtype"])).reshape(-1))
                arr = flat
                for size in reversed(shape):  # innermost dimension first
                    arr = pa.FixedSizeListArray.from_arrays(arr, size)
            arrays.append(arr)
            fields.append(key)
        return pa.Table.from_arrays(arrays, names=fields)

    def nbytes(self) -> int:
        return sum(a.nbytes for v in self.cols.values() for a in v)

    def clear(self) -> None:
        self.cols = {}


def export_lerobot(recording: Path, dest: Path, out_cfg, export_cfg, window_cfg=None) -> list[str]:
    """Write the LeRobot v3.0 dataset of ``recording`` into the (empty, staged) directory ``dest``."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    from dabi_exp.augment.by_name import augmenter_by_name
    from dabi_exp.formats.h264 import H264Writer

    start = time.perf_counter()
    recording = Path(recording)
    info = load_dataset_info(recording)
    episodes = load_dataset(recording)
    aug_name = str(export_cfg.get("augment", "downsample"))
    augmenter: Augmenter = augmenter_by_name(aug_name, window_cfg, key="export.augment")
    cameras = list(info["cameras"])
    rates = {n: info["cameras"][n] for n in cameras}
    fps, fps_line = dataset_fps(rates, out_cfg, recording / "dataset.yaml")
    camera_hz = rates[cameras[0]]  # rows follow the first camera, so its rate sets the window ratio
    ratio = int(round(info["robot_hz"] / camera_hz))
    if ratio < 1:
        raise ConvertError(f"output=lerobot: robot rate {info['robot_hz']:g} Hz is below the camera rate")
    offsets = window_offsets(ratio)
    template = str(out_cfg.get("task") or "{task}")
    crf = int(out_cfg.get("crf", 18))
    joints = info.get("joints", JOINTS)

    shapes = {}
    for n in cameras:
        h, w = episodes[0].cameras[n].image_shape
        shapes[n] = (h + h % 2, w + w % 2)  # H.264 yuv420p: even sizes (edge row/column added)
    features: dict[str, dict] = {}
    for n in cameras:
        h, w = shapes[n]
        features[f"{L.IMAGE_PREFIX}{n}"] = {
            "dtype": "video", "shape": [h, w, 3], "names": ["height", "width", "channels"],
            "info": {"video.height": h, "video.width": w, "video.codec": "h264", "video.pix_fmt": "yuv420p",
                     "video.is_depth_map": False, "video.fps": fps, "video.channels": 3, "has_audio": False,
                     "is_depth_map": False}}
    names = _names(joints)
    features["observation.state"] = {"dtype": "float32", "shape": [STATE_DIM], "names": names}
    features["action"] = {"dtype": "float32", "shape": [STATE_DIM], "names": names}
    features["observation.follower_window"] = {"dtype": "float32", "shape": [ratio, STATE_DIM],
                                               "names": ["sample", "dim"]}
    features["action.leader_window"] = {"dtype": "float32", "shape": [ratio, STATE_DIM], "names": ["sample", "dim"]}
    # Not under observation.* / action*: LeRobot would feed these to the policy and normalize them
    # (a bool cannot be normalized; absolute stamps are no policy input). Stamps stay float64: in
    # float32 a stamp 60 s into an episode is only good to 4 us.
    features[L.PAD_KEY] = {"dtype": "bool", "shape": [ratio], "names": None}
    features[L.ROBOT_TIME_KEY] = {"dtype": "float64", "shape": [1], "names": None}
    for n in cameras:
        features[L.CAMERA_TIME_PREFIX + n] = {"dtype": "float64", "shape": [1], "names": None}
    features.update({k: dict(v) for k, v in L.DEFAULT_FEATURES.items()})

    tasks: list[str] = []
    episode_rows: list[dict] = []
    episode_stats: list[dict] = []
    columns = _Columns()
    data_chunk, data_file = 0, 0
    global_row = 0
    video_dir = {n: dest / L.VIDEO_PATH.format(video_key=f"{L.IMAGE_PREFIX}{n}", chunk_index=0, file_index=0)
                 for n in cameras}
    writers = {n: H264Writer(video_dir[n], fps, crf=crf, gop=fps) for n in cameras}
    video_frames = 0  # frames written so far to each camera's video (all cameras in step)
    per_copy_frames = []
    repeated = {n: 0 for n in cameras[1:]}  # frames another camera shows twice / never, to follow the rows
    left_out = {n: 0 for n in cameras[1:]}
    try:
        for d, ep in enumerate(episodes):
            where = f"{ep.path}"
            rows = camera_rows(ep, cameras)
            frame_t = ep.cameras[cameras[0]].t
            n_frames = len(frame_t)
            row_t = {n: ep.cameras[n].t[rows[n]] for n in cameras}
            for n in cameras[1:]:
                shown = len(np.unique(rows[n]))
                repeated[n] += len(rows[n]) - shown
                left_out[n] += len(ep.cameras[n].t) - shown
            cam_stats = {}
            for n in cameras:
                frames = np.asarray(ep.cameras[n].frames)[rows[n]]
                for img in frames:
                    writers[n].write(img)
                cam_stats[n] = L.image_stats(frames[:: max(1, len(frames) // 100)])
            demo_video_start = video_frames
            video_frames += n_frames
            anchor = nearest_index(ep.robot_t, frame_t)
            win = anchor[:, None] + offsets[None, :]
            pad = (win < 0) | (win >= len(ep.robot_t))
            win = np.clip(win, 0, len(ep.robot_t) - 1)
            f_win, l_win = ep.follower[win], ep.leader[win]
            task = template.format(object=str(ep.meta.get("object")).replace("_", " "),
                                   task=str(info.get("task", "task")).replace("_", " "))
            if task not in tasks:
                tasks.append(task)
            task_index = tasks.index(task)
            plans = augmenter.plans(ep.robot_t, frame_t)
            for c, plan in enumerate(plans):
                plan = np.asarray(plan, dtype=np.int64)
                lo, hi = contiguous(plan >= 0, f"{where} copy {c} of export.augment={aug_name}")
                length = hi - lo
                if length == 0:
                    continue
                sel = np.arange(lo, hi)
                paired = plan[sel]
                e_index = len(episode_rows)
                cols = {
                    "observation.state": ep.follower[paired], "action": ep.leader[paired],
                    "observation.follower_window": f_win[sel], "action.leader_window": l_win[sel],
                    L.PAD_KEY: pad[sel], L.ROBOT_TIME_KEY: ep.robot_t[paired],
                    **{L.CAMERA_TIME_PREFIX + n: row_t[n][sel] for n in cameras},
                    "timestamp": (np.arange(length) / fps).astype(np.float32),
                    "frame_index": np.arange(length, dtype=np.int64),
                    "episode_index": np.full(length, e_index, np.int64),
                    "index": np.arange(global_row, global_row + length, dtype=np.int64),
                    "task_index": np.full(length, task_index, np.int64),
                }
                columns.add(**cols)
                stats = {k: L.feature_stats(v.reshape(length, *features[k]["shape"])) for k, v in cols.items()}
                for n in cameras:
                    stats[f"{L.IMAGE_PREFIX}{n}"] = cam_stats[n]
                episode_stats.append(stats)
                row = {"episode_index": e_index, "tasks": [task], "length": length,
                       "data/chunk_index": data_chunk, "data/file_index": data_file,
                       "dataset_from_index": global_row, "dataset_to_index": global_row + length}
                for n in cameras:
                    key = f"{L.IMAGE_PREFIX}{n}"
                    row[f"videos/{key}/chunk_index"] = 0
                    row[f"videos/{key}/file_index"] = 0
                    row[f"videos/{key}/from_timestamp"] = (demo_video_start + lo) / fps
                    row[f"videos/{key}/to_timestamp"] = (demo_video_start + hi) / fps
                row["meta/episodes/chunk_index"] = 0
                row["meta/episodes/file_index"] = 0
                row["dabi/demo"] = ep.path.name if ep.path else str(d)
                row["dabi/copy"] = c
                row["dabi/object"] = str(ep.meta.get("object"))
                row["dabi/trained"] = bool(ep.meta.get("trained", False))
                # the demo's whole meta.yaml (source: sim|real, bag, seed, ...), so a round trip keeps it
                row["dabi/meta"] = json.dumps(plain_values(ep.meta), default=str)
                episode_rows.append(row)
                per_copy_frames.append(length)
                global_row += length
                if columns.nbytes() >= L.DATA_FILES_SIZE_IN_MB * 1024 * 1024:
                    _write_data(dest, columns, features, data_chunk, data_file)
                    data_chunk, data_file = L.next_file(data_chunk, data_file)
        if not episode_rows:
            raise ConvertError(f"output=lerobot: export.augment={aug_name} paired no frame of {recording}")
        if columns.cols:
            _write_data(dest, columns, features, data_chunk, data_file)
        for w in writers.values():
            w.close()
    except BaseException:
        for w in writers.values():
            w.abort()
        raise

    # meta/episodes: per-episode stats flattened as stats/<feature>/<stat>, like LeRobot's
    for row, stats in zip(episode_rows, episode_stats):
        for key, st in stats.items():
            for s, v in st.items():
                row[f"stats/{key}/{s}"] = np.asarray(v).tolist()
    ep_path = dest / L.EPISODES_PATH.format(chunk_index=0, file_index=0)
    ep_path.parent.mkdir(parents=True, exist_ok=True)
    pq.write_table(pa.Table.from_pylist(episode_rows), ep_path)
    tasks_path = dest / L.TASKS_PATH
    pq.write_table(L.tasks_table(tasks), tasks_path)
    stats = {key: L.merge_stats([s[key] for s in episode_stats]) for key in episode_stats[0]}
    (dest / L.STATS_PATH).write_text(L.to_json(stats))
    total_frames = int(sum(per_copy_frames))
    meta = {
        "codebase_version": L.CODEBASE_VERSION, "robot_type": out_cfg.get("robot_type"),
        "total_episodes": len(episode_rows), "total_frames": total_frames, "total_tasks": len(tasks),
        "chunks_size": L.CHUNKS_SIZE, "data_files_size_in_mb": L.DATA_FILES_SIZE_IN_MB,
        "video_files_size_in_mb": L.VIDEO_FILES_SIZE_IN_MB, "fps": fps,
        "splits": {"train": f"0:{len(episode_rows)}"},
        "data_path": L.DATA_PATH, "video_path": L.VIDEO_PATH, "features": features,
    }
    (dest / L.INFO_PATH).write_text(L.to_json(meta))
    provenance = {
        "source": str(recording.resolve()), "augment": aug_name, "augmenter": repr(augmenter),
        "demos": len(episodes), "copies_per_demo": [sum(1 for r in episode_rows if r["dabi/demo"] == (e.path.name if e.path else str(i)))
                                                      for i, e in enumerate(episodes)],
        "robot_hz": info["robot_hz"], "camera_hz": rates, "fps": fps, "window_ratio": ratio,
        "window_offsets": offsets.tolist(), "cameras": cameras,
        "action": "leader at the paired robot sample (same sample as observation.state)",
    }
    (dest / L.PROVENANCE_PATH).write_text(json.dumps(provenance, indent=2))
    lines = [fps_line]
    for n in cameras[1:]:
        lines.append(f"output=lerobot: rows follow camera {cameras[0]!r}; {n!r} gives its frame nearest each row "
                     f"({repeated[n]} shown twice, {left_out[n]} left out, over {len(episodes)} demo(s))")
    return [*lines, (f"output=lerobot: {len(episodes)} demo(s) x export.augment={aug_name} -> {len(episode_rows)} "
                     f"episode(s), {total_frames} frames at {fps} fps, window R={ratio}, {len(cameras)} H.264 "
                     f"video(s) of {video_frames} frames, in {time.perf_counter() - start:.2f} s")]


def _write_data(dest: Path, columns: _Columns, features: dict, chunk: int, file: int) -> None:
    import pyarrow.parquet as pq

    path = dest / L.DATA_PATH.format(chunk_index=chunk, file_index=file)
    path.parent.mkdir(parents=True, exist_ok=True)
    pq.write_table(columns.table(features), path)
    columns.clear()
