"""The LeRobot v3.0 dataset layout, as LeRobot documents it (facts, written here without lerobot,
which cannot be installed beside this torch)::

    meta/info.json                                    schema: features, fps, counts, path templates
    meta/stats.json                                   per-feature min/max/mean/std/count/quantiles
    meta/tasks.parquet                                task (the index) -> task_index
    meta/episodes/chunk-000/file-000.parquet          one row per episode: length, tasks, row range
                                                      in the data files, time range in each video
    data/chunk-000/file-000.parquet                   one row per frame, many episodes per file
    videos/<video key>/chunk-000/file-000.mp4         frames of many episodes, one file per camera

Every frame row carries ``timestamp`` (float32, seconds from its episode's start, ``frame_index /
fps``), ``frame_index``, ``episode_index``, ``index`` (over the dataset) and ``task_index``; a video
frame is found at ``from_timestamp + timestamp`` in its episode's video file.
"""

from __future__ import annotations

import json

import numpy as np

from dabi_exp.formats.recording import plain_values

CODEBASE_VERSION = "v3.0"
CHUNKS_SIZE = 1000  # files per chunk directory
DATA_FILES_SIZE_IN_MB = 100
VIDEO_FILES_SIZE_IN_MB = 200
INFO_PATH = "meta/info.json"
STATS_PATH = "meta/stats.json"
TASKS_PATH = "meta/tasks.parquet"
EPISODES_PATH = "meta/episodes/chunk-{chunk_index:03d}/file-{file_index:03d}.parquet"
DATA_PATH = "data/chunk-{chunk_index:03d}/file-{file_index:03d}.parquet"
VIDEO_PATH = "videos/{video_key}/chunk-{chunk_index:03d}/file-{file_index:03d}.mp4"
QUANTILES = (0.01, 0.10, 0.50, 0.90, 0.99)
DEFAULT_FEATURES = {
    "timestamp": {"dtype": "float32", "shape": [1], "names": None},
    "frame_index": {"dtype": "int64", "shape": [1], "names": None},
    "episode_index": {"dtype": "int64", "shape": [1], "names": None},
    "index": {"dtype": "int64", "shape": [1], "names": None},
    "task_index": {"dtype": "int64", "shape": [1], "names": None},
}
IMAGE_PREFIX = "observation.images."
# LeRobot feeds every non-video feature whose key starts with "observation" or "action" to the
# policy as a STATE / ACTION input and normalizes it (lerobot/datasets/utils.py,
# dataset_to_policy_features); keys outside both are loaded but never fed. The exporter's
# bookkeeping columns live there, under its own prefix.
DABI_PREFIX = "dabi."
PAD_KEY = DABI_PREFIX + "window_is_pad"  # bool [R]: that window sample repeats the recording's edge
ROBOT_TIME_KEY = DABI_PREFIX + "robot_time"  # float64: native stamp of the paired robot sample
CAMERA_TIME_PREFIX = DABI_PREFIX + "camera_time."  # + camera name, float64: native stamp of its frame
# Names an older export used for the same stamps (read by the import, never written).
LEGACY_ROBOT_TIME_KEY = "observation.robot_time"
LEGACY_CAMERA_TIME_KEY = "observation.camera_time"  # the first camera only
# Where this exporter keeps what LeRobot has no field for (source recording, augmenter, copies).
PROVENANCE_PATH = "meta/dabi_exp.json"


def next_file(chunk_index: int, file_index: int) -> tuple[int, int]:
    """The file after (chunk, file): a chunk directory holds CHUNKS_SIZE files."""
    file_index += 1
    if file_index == CHUNKS_SIZE:
        return chunk_index + 1, 0
    return chunk_index, file_index


def feature_stats(values: np.ndarray) -> dict[str, np.ndarray]:
    """LeRobot's per-feature statistics over the frame axis (axis 0), keeping the feature's shape."""
    v = np.asarray(values, dtype=np.float64)
    stats = {"min": v.min(axis=0), "max": v.max(axis=0), "mean": v.mean(axis=0), "std": v.std(axis=0),
             "count": np.array([len(v)])}
    for q in QUANTILES:
        stats[f"q{int(round(q * 100)):02d}"] = np.quantile(v, q, axis=0)
    return stats


def image_stats(frames: np.ndarray) -> dict[str, np.ndarray]:
    """Per-channel statistics of uint8 [F, H, W, 3] frames scaled to [0, 1], shaped [3, 1, 1]."""
    f = np.asarray(frames, dtype=np.float64) / 255.0
    per_channel = f.reshape(-1, f.shape[-1])
    stats = feature_stats(per_channel)
    out = {k: (v.reshape(-1, 1, 1) if k != "count" else np.array([len(frames)])) for k, v in stats.items()}
    return out


def merge_stats(parts: list[dict[str, np.ndarray]]) -> dict[str, np.ndarray]:
    """Dataset statistics from per-episode ones: exact min/max/mean/std/count; quantiles as the
    count-weighted mean of the episodes' quantiles (LeRobot aggregates quantiles approximately too)."""
    counts = np.array([float(p["count"][0]) for p in parts])
    w = counts / counts.sum()
    mean = sum(wi * p["mean"] for wi, p in zip(w, parts))
    var = sum(wi * (p["std"] ** 2 + (p["mean"] - mean) ** 2) for wi, p in zip(w, parts))
    out = {"min": np.min([p["min"] for p in parts], axis=0), "max": np.max([p["max"] for p in parts], axis=0),
           "mean": mean, "std": np.sqrt(var), "count": np.array([int(counts.sum())])}
    for key in parts[0]:
        if key.startswith("q"):
            out[key] = sum(wi * p[key] for wi, p in zip(w, parts))
    return out


def to_json(obj) -> str:
    return json.dumps(plain_values(obj), indent=4)


def tasks_table(tasks: list[str]):
    """``meta/tasks.parquet``: LeRobot writes it from pandas with the task string as the index, so
    the pandas metadata that marks ``task`` as the index is written here too (no pandas needed)."""
    import pyarrow as pa

    table = pa.table({"task_index": pa.array(range(len(tasks)), pa.int64()), "task": pa.array(tasks, pa.string())})
    pandas_meta = {
        "index_columns": ["task"],
        "column_indexes": [{"name": None, "field_name": None, "pandas_type": "unicode", "numpy_type": "object",
                            "metadata": {"encoding": "UTF-8"}}],
        "columns": [
            {"name": "task_index", "field_name": "task_index", "pandas_type": "int64", "numpy_type": "int64",
             "metadata": None},
            {"name": "task", "field_name": "task", "pandas_type": "unicode", "numpy_type": "object",
             "metadata": None},
        ],
        "creator": {"library": "pyarrow", "version": pa.__version__},
        "pandas_version": "2.2.0",
    }
    return table.replace_schema_metadata({b"pandas": json.dumps(pandas_meta).encode()})
