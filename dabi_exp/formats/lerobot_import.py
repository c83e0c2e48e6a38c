"""LeRobot v3.0 dataset -> dabi recording (pyarrow + PyAV, no lerobot package).

A LeRobot dataset has one rate: state, action and every camera at ``fps``. So the recording has
ratio 1: each frame has exactly one robot sample, and only Method 1 (``augment=downsample``) has
anything to pair; forward / dabi / nearest make one copy identical to it. Each LeRobot episode
becomes one episode: ``observation.state`` -> follower, ``action`` -> leader (both must be the
15-vector: angle, velocity, torque of 5 joints).

Times: an export of dabi-exp carries each row's native stamps (``dabi.robot_time``,
``dabi.camera_time.<camera>``), and they become ``t`` again, with the measured rates in
dataset.yaml; a camera that showed one frame on two rows (to follow the first camera) gets it
once. Where the stamps would not pair each frame with its own row (an augmented copy whose robot
samples lie half a frame period or more from its frames), and for datasets without them, ``t`` is
LeRobot's ``timestamp`` (frame_index / fps) and the stamps, if any, go to an extra ``native_t``
column. The demo's ``meta.yaml`` (``dabi/meta`` in meta/episodes: source, bag, ...) comes back too.
"""

from __future__ import annotations

import json
from collections import defaultdict
from pathlib import Path

import cv2
import numpy as np
import yaml

from dabi_exp.formats import lerobot_layout as L
from dabi_exp.formats.ros2 import ConvertError
from dabi_exp.tasks.seam import known_trained
from dabi_exp.formats.recording import (
    JOINTS,
    ROBOT_COLUMNS,
    STATE_DIM,
    RecordingError,
    load_dataset,
    write_dataset_info,
)

RATIO_ONE_NOTE = ("single-rate LeRobot data: robot and cameras both at {fps} Hz (ratio 1), so only "
                  "Method 1 (augment=downsample) has anything to pair; forward, dabi and nearest give "
                  "one copy identical to it")


def _read_info(root: Path) -> dict:
    path = root / L.INFO_PATH
    if not path.is_file():
        raise ConvertError(f"input.path {root}: {L.INFO_PATH} is missing (not a LeRobot dataset)")
    try:
        info = json.loads(path.read_text())
    except json.JSONDecodeError as e:
        raise ConvertError(f"{path}: not valid JSON ({e})") from None
    if info.get("codebase_version") != L.CODEBASE_VERSION:
        raise ConvertError(f"{path}: codebase_version is {info.get('codebase_version')!r}; this importer reads "
                           f"LeRobot {L.CODEBASE_VERSION} (convert older ones with LeRobot's own script first)")
    for key in ("fps", "features", "data_path"):
        if key not in info:
            raise ConvertError(f"{path}: field {key!r} is missing")
    return info


def _check_vector(info: dict, key: str, where: Path) -> None:
    ft = info["features"].get(key)
    if ft is None:
        raise ConvertError(f"{where}: feature {key!r} is missing (features: {sorted(info['features'])})")
    if list(ft.get("shape", [])) != [STATE_DIM]:
        raise ConvertError(f"{where}: feature {key!r} has shape {ft.get('shape')}; dabi-exp needs the "
                           f"{STATE_DIM}-vector [angle x5, velocity x5, torque x5] of one arm")


def _episodes(root: Path):
    import pyarrow.parquet as pq

    files = sorted((root / "meta" / "episodes").glob("chunk-*/file-*.parquet"))
    if not files:
        raise ConvertError(f"input.path {root}: no meta/episodes/chunk-*/file-*.parquet")
    rows = []
    for f in files:
        rows += pq.read_table(f).to_pylist()
    return sorted(rows, key=lambda r: r["episode_index"])


def _native_times(info: dict, cols: list[str], video_keys: list[str]) -> tuple[str | None, dict[str, str]]:
    """The columns with the native stamps of the robot sample and of each camera's frame, if any."""
    feats = info["features"]
    robot = next((k for k in (L.ROBOT_TIME_KEY, L.LEGACY_ROBOT_TIME_KEY) if k in feats and k in cols), None)
    cams = {}
    for i, key in enumerate(video_keys):
        name = key[len(L.IMAGE_PREFIX):] if key.startswith(L.IMAGE_PREFIX) else None
        col = L.CAMERA_TIME_PREFIX + name if name is not None else None
        if col in feats and col in cols:
            cams[key] = col
        elif i == 0 and L.LEGACY_CAMERA_TIME_KEY in feats and L.LEGACY_CAMERA_TIME_KEY in cols:
            cams[key] = L.LEGACY_CAMERA_TIME_KEY
    if robot is None or len(cams) != len(video_keys):
        return None, {}
    return robot, cams


def _why_not_native(robot_t: np.ndarray, row_t: np.ndarray, cam_t: dict[str, np.ndarray]) -> str | None:
    """Why these native stamps cannot be the recording's clock at ratio 1 (None: they can).

    ``row_t``: the first camera's stamp on each row (the rows follow it); ``cam_t``: each camera's
    stamps with repeats dropped."""
    if len(robot_t) < 2 or np.any(np.diff(robot_t) <= 0):
        return "the robot stamps are not strictly increasing"
    half = 0.5 * float(np.median(np.diff(robot_t)))
    gap = np.abs(row_t - robot_t)
    if gap.max() >= half:
        return (f"row {int(np.argmax(gap))}'s robot sample lies {gap.max() * 1e3:.2f} ms from its frame, half a "
                f"period or more (an augmented copy): by the stamps it would pair with another row")
    for name, t in cam_t.items():
        if t[0] < robot_t[0] - half or t[-1] > robot_t[-1] + half:
            return f"camera {name}'s frames run outside the robot samples' span"
    return None


def import_lerobot(cfg, dest: Path) -> list[str]:
    import av
    import pyarrow.parquet as pq

    root = Path(str(cfg.path))
    info = _read_info(root)
    where = root / L.INFO_PATH
    state_key = str(cfg.get("state_key") or "observation.state")
    action_key = str(cfg.get("action_key") or "action")
    _check_vector(info, state_key, where)
    _check_vector(info, action_key, where)
    fps = float(info["fps"])
    video_keys = [k for k, ft in info["features"].items() if ft.get("dtype") == "video"]
    if not video_keys:
        raise ConvertError(f"{where}: no video features; dabi-exp needs at least one camera")
    cam_names = {k: k[len(L.IMAGE_PREFIX):] if k.startswith(L.IMAGE_PREFIX) else k.replace(".", "_")
                 for k in video_keys}
    episodes = _episodes(root)

    # data rows of every episode, from however many data files they span
    tables: dict[tuple, dict] = {}
    robot_col, cam_cols = None, {}
    rows = []  # per episode: meta, timestamps, state, action, native stamps (or None)
    for ep in episodes:
        fkey = (ep["data/chunk_index"], ep["data/file_index"])
        if fkey not in tables:
            path = root / info["data_path"].format(chunk_index=fkey[0], file_index=fkey[1])
            if not path.is_file():
                raise ConvertError(f"{path}: data file of episode {ep['episode_index']} is missing")
            names = pq.read_schema(path).names
            robot_col, cam_cols = _native_times(info, names, video_keys)
            wanted = ["index", "timestamp", state_key, action_key]
            wanted += [c for c in (robot_col, *cam_cols.values()) if c is not None and c not in wanted]
            t = pq.read_table(path, columns=wanted).to_pydict()
            tables[fkey] = {"index": np.asarray(t["index"]), "timestamp": np.asarray(t["timestamp"], np.float64),
                            "state": np.asarray(t[state_key], np.float64),
                            "action": np.asarray(t[action_key], np.float64),
                            "robot_t": None if robot_col is None else np.asarray(t[robot_col], np.float64),
                            "cam_t": {k: np.asarray(t[c], np.float64) for k, c in cam_cols.items()}}
        tab = tables[fkey]
        sel = (tab["index"] >= ep["dataset_from_index"]) & (tab["index"] < ep["dataset_to_index"])
        if sel.sum() != ep["length"]:
            raise ConvertError(f"{root}: episode {ep['episode_index']} has length {ep['length']} in meta/episodes "
                               f"but {int(sel.sum())} rows in its data file")
        meta = {}
        if ep.get("dabi/meta"):  # the demo's own meta.yaml, as the export carried it
            try:
                meta = dict(json.loads(ep["dabi/meta"]))
            except (json.JSONDecodeError, TypeError, ValueError) as e:
                raise ConvertError(f"{root / 'meta' / 'episodes'}: episode {ep['episode_index']}: column dabi/meta "
                                   f"is not a JSON mapping of meta.yaml fields ({e})") from None
        meta.update({"object": cfg.get("object") or meta.get("object") or ep.get("dabi/object"),
                     "trained": cfg.get("trained"), "source": meta.get("source", "real"),
                     "lerobot_episode": int(ep["episode_index"]), "task": (ep.get("tasks") or [None])[0]})
        if ep.get("dabi/demo") is not None:
            meta["dabi_demo"], meta["dabi_copy"] = ep["dabi/demo"], ep.get("dabi/copy")
        if meta["trained"] is None:
            meta["trained"] = ep.get("dabi/trained")
        if not isinstance(meta["object"], str):
            raise ConvertError(f"{root}: episode {ep['episode_index']} has no object name: set input.object=NAME")
        if meta["trained"] is None:
            task_name = str(cfg.get("task") or "put_in_drawer")
            meta["trained"] = known_trained(task_name, meta["object"])
            if meta["trained"] is None:
                raise ConvertError(f"{root}: object {meta['object']!r} is not one of task {task_name!r}'s: "
                                   "set input.trained")
        native = None
        if tab["robot_t"] is not None and len(tab["cam_t"]) == len(video_keys):
            native = {"robot": tab["robot_t"][sel], **{k: v[sel] for k, v in tab["cam_t"].items()}}
        rows.append((ep, meta, tab["timestamp"][sel], tab["state"][sel], tab["action"][sel], native))

    # The native stamps are the clock only if they are that for every episode (one dataset, one rule).
    why = "the dataset has no native stamps (dabi.robot_time, dabi.camera_time.<camera>)"
    if all(r[5] is not None for r in rows):
        why = None
        for ep, _m, _ts, _s, _a, native in rows:
            cam_t = {cam_names[k]: _unique(native[k])[0] for k in video_keys}
            reason = _why_not_native(native["robot"], native[video_keys[0]], cam_t)
            if reason:
                why = f"LeRobot episode {ep['episode_index']}: {reason}"
                break
    use_native = why is None

    requests: dict[str, dict[tuple, dict[int, list]]] = {k: defaultdict(lambda: defaultdict(list)) for k in video_keys}
    robot_dt, cam_dt = [], {k: [] for k in video_keys}
    for n, (ep, meta, ts, state, action, native) in enumerate(rows):
        ep_dir = dest / f"episode_{n:04d}"
        (ep_dir / "cameras").mkdir(parents=True)
        (ep_dir / "meta.yaml").write_text(yaml.safe_dump(meta, sort_keys=False))
        t = native["robot"] if use_native else ts - ts[0]
        table, header = np.column_stack([t, action, state]), list(ROBOT_COLUMNS)
        if native is not None and not use_native:  # kept beside the clock (the loader reads columns by name)
            table, header = np.column_stack([table, native["robot"]]), header + ["native_t"]
        np.savetxt(ep_dir / "robot.csv", table, fmt="%.9g", delimiter=",", header=",".join(header), comments="")
        robot_dt.append(np.diff(t))
        for key in video_keys:
            cam_dir = ep_dir / "cameras" / cam_names[key]
            cam_dir.mkdir()
            keep = np.arange(len(ts))
            if use_native:
                cam_t, keep = _unique(native[key])
                table, header = np.column_stack([np.arange(len(keep)), cam_t]), "frame,t"
            else:
                table, header = np.column_stack([keep, t]), "frame,t"
                if native is not None:
                    table, header = np.column_stack([table, native[key]]), "frame,t,native_t"
            np.savetxt(cam_dir / "timestamps.csv", table, fmt=["%d"] + ["%.9g"] * (table.shape[1] - 1),
                       delimiter=",", header=header, comments="")
            cam_dt[key].append(np.diff(table[:, 1]))
            vkey = (ep[f"videos/{key}/chunk_index"], ep[f"videos/{key}/file_index"])
            start = float(ep[f"videos/{key}/from_timestamp"])
            for i, row in enumerate(keep):
                frame = int(round((start + ts[row]) * fps))
                requests[key][vkey][frame].append(cam_dir / f"{i:06d}.png")

    # decode each video once, front to back, writing every frame some episode asked for
    for key in video_keys:
        for (chunk, file), wanted in requests[key].items():
            path = root / info["video_path"].format(video_key=key, chunk_index=chunk, file_index=file)
            if not path.is_file():
                raise ConvertError(f"{path}: video of {key} is missing")
            last = max(wanted)
            with av.open(str(path)) as container:
                stream = container.streams.video[0]
                got = 0
                for frame in container.decode(stream):
                    i = int(round(float(frame.time) * fps)) if frame.time is not None else got
                    got += 1
                    if i in wanted:
                        bgr = frame.to_ndarray(format="bgr24")
                        for target in wanted.pop(i):
                            cv2.imwrite(str(target), bgr, [cv2.IMWRITE_PNG_COMPRESSION, 1])
                    if i >= last:
                        break
            if wanted:
                raise ConvertError(f"{path}: {len(wanted)} frame(s) asked for by meta/episodes are not in the "
                                   f"video (first: frame {min(wanted)} at {min(wanted) / fps:.3f} s)")

    joints = list(cfg.get("joints") or JOINTS)
    if use_native:  # declared rates as input=ros2 declares them: the median measured one
        robot_hz = round(1.0 / float(np.median(np.concatenate(robot_dt))), 3)
        cams = {cam_names[k]: round(1.0 / float(np.median(np.concatenate(cam_dt[k]))), 3) for k in video_keys}
        clock = "times: the export's native stamps (dabi.robot_time, dabi.camera_time.<camera>)"
    else:
        robot_hz, cams = fps, {cam_names[k]: fps for k in video_keys}
        clock = f"times: frame_index / fps, as {why}" + \
            ("; the native stamps are in the extra column native_t" if all(r[5] is not None for r in rows) else "")
    note = RATIO_ONE_NOTE.format(fps=f"{fps:g}")
    write_dataset_info(dest, robot_hz=robot_hz, cameras=cams, joints=joints,
                       task=str(cfg.get("task") or "put_in_drawer"), converted_from="lerobot", note=note)
    try:
        load_dataset(dest)
    except RecordingError as e:
        raise ConvertError(f"input=lerobot: the imported episodes fail the recording checks: "
                           f"{str(e).replace(str(dest), '<output>')}") from None
    return [(f"input=lerobot: {len(episodes)} episode(s), {sum(e['length'] for e in episodes)} frames at "
             f"{fps:g} fps, cameras {list(cam_names.values())} from {root}"), f"  {clock}", f"NOTE: {note}"]


def _unique(t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Stamps with repeats dropped (a frame shown on two rows), and the row of each one kept."""
    keep = np.concatenate(([0], np.flatnonzero(np.diff(t) != 0) + 1)) if len(t) else np.zeros(0, np.int64)
    return t[keep], keep
