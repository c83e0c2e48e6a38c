"""LeRobot v3.0 dataset -> dabi recording (pyarrow + PyAV, no lerobot package).

A LeRobot dataset has one rate: state, action and every camera at ``fps``. So the recording has
robot_hz = camera hz = fps, ratio 1: each frame has exactly one robot sample, and only Method 1
(``augment=downsample``) has anything to pair; forward / dabi / nearest make one copy identical to
it. Each LeRobot episode becomes one episode: ``observation.state`` -> follower, ``action`` ->
leader (both must be the 15-vector: angle, velocity, torque of 5 joints), ``timestamp`` -> t.
"""

from __future__ import annotations

import json
from collections import defaultdict
from pathlib import Path

import cv2
import numpy as np
import yaml

from dabi_exp.convert import lerobot_layout as L
from dabi_exp.convert.ros2 import ConvertError
from dabi_exp.objects import OBJECTS
from dabi_exp.recording import (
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
    dirs = []
    requests: dict[str, dict[tuple, dict[int, list]]] = {k: defaultdict(lambda: defaultdict(list)) for k in video_keys}
    for n, ep in enumerate(episodes):
        fkey = (ep["data/chunk_index"], ep["data/file_index"])
        if fkey not in tables:
            path = root / info["data_path"].format(chunk_index=fkey[0], file_index=fkey[1])
            if not path.is_file():
                raise ConvertError(f"{path}: data file of episode {ep['episode_index']} is missing")
            t = pq.read_table(path, columns=["index", "timestamp", state_key, action_key]).to_pydict()
            tables[fkey] = {"index": np.asarray(t["index"]), "timestamp": np.asarray(t["timestamp"], np.float64),
                            "state": np.asarray(t[state_key], np.float64),
                            "action": np.asarray(t[action_key], np.float64)}
        tab = tables[fkey]
        sel = (tab["index"] >= ep["dataset_from_index"]) & (tab["index"] < ep["dataset_to_index"])
        if sel.sum() != ep["length"]:
            raise ConvertError(f"{root}: episode {ep['episode_index']} has length {ep['length']} in meta/episodes "
                               f"but {int(sel.sum())} rows in its data file")
        ts = tab["timestamp"][sel]
        meta = {"object": cfg.get("object") or ep.get("dabi/object"), "trained": cfg.get("trained"),
                "source": "real", "lerobot_episode": int(ep["episode_index"]),
                "task": (ep.get("tasks") or [None])[0]}
        if meta["trained"] is None:
            meta["trained"] = ep.get("dabi/trained")
        if not isinstance(meta["object"], str):
            raise ConvertError(f"{root}: episode {ep['episode_index']} has no object name: set input.object=NAME")
        if meta["trained"] is None:
            if meta["object"] not in OBJECTS:
                raise ConvertError(f"{root}: object {meta['object']!r} is not one of the paper's: set input.trained")
            meta["trained"] = OBJECTS[meta["object"]].trained
        ep_dir = dest / f"episode_{n:04d}"
        (ep_dir / "cameras").mkdir(parents=True)
        (ep_dir / "meta.yaml").write_text(yaml.safe_dump(meta, sort_keys=False))
        t = ts - ts[0]
        np.savetxt(ep_dir / "robot.csv", np.column_stack([t, tab["action"][sel], tab["state"][sel]]), fmt="%.9g",
                   delimiter=",", header=",".join(ROBOT_COLUMNS), comments="")
        for key in video_keys:
            cam_dir = ep_dir / "cameras" / cam_names[key]
            cam_dir.mkdir()
            np.savetxt(cam_dir / "timestamps.csv", np.column_stack([np.arange(len(t)), t]), fmt=["%d", "%.9g"],
                       delimiter=",", header="frame,t", comments="")
            vkey = (ep[f"videos/{key}/chunk_index"], ep[f"videos/{key}/file_index"])
            start = float(ep[f"videos/{key}/from_timestamp"])
            for i, tt in enumerate(ts):
                frame = int(round((start + tt) * fps))
                requests[key][vkey][frame].append(cam_dir / f"{i:06d}.png")
        dirs.append(ep_dir)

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
    note = RATIO_ONE_NOTE.format(fps=f"{fps:g}")
    write_dataset_info(dest, robot_hz=fps, cameras={cam_names[k]: fps for k in video_keys}, joints=joints,
                       task=str(cfg.get("task") or "put_in_drawer"), converted_from="lerobot", note=note)
    try:
        load_dataset(dest)
    except RecordingError as e:
        raise ConvertError(f"input=lerobot: the imported episodes fail the recording checks: "
                           f"{str(e).replace(str(dest), '<output>')}") from None
    return [f"input=lerobot: {len(episodes)} episode(s), {sum(e['length'] for e in episodes)} frames at "
            f"{fps:g} fps, cameras {list(cam_names.values())} from {root}", f"NOTE: {note}"]
