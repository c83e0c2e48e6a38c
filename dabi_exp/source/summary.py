"""A human-readable summary of a recordings directory (what `dabi_exp.record` prints)."""

from __future__ import annotations

from collections import Counter
from pathlib import Path

import numpy as np

from dabi_exp.formats.recording import Episode


def summarize(root: Path, episodes: list[Episode], info: dict) -> str:
    durations = np.array([e.duration for e in episodes])
    robot_hz = [1.0 / np.median(np.diff(e.robot_t)) for e in episodes]
    lines = [
        f"Recordings: {root}",
        f"  task: {info.get('task', '?')}   format: {info.get('format')}",
        f"  episodes: {len(episodes)}   total {durations.sum():.1f} s   "
        f"duration min/mean/max {durations.min():.2f}/{durations.mean():.2f}/{durations.max():.2f} s",
        f"  robot: declared {info['robot_hz']:g} Hz, measured {np.mean(robot_hz):.1f} Hz, "
        f"{sum(len(e.robot_t) for e in episodes)} samples",
    ]
    for name, hz in info["cameras"].items():
        frames = sum(len(e.cameras[name].t) for e in episodes)
        measured = np.mean([1.0 / np.median(np.diff(e.cameras[name].t)) for e in episodes])
        h, w = episodes[0].cameras[name].image_shape
        lines.append(f"  camera {name}: declared {hz:g} Hz, measured {measured:.1f} Hz, "
                     f"{frames} frames at {h}x{w}")
    objects = Counter(str(e.meta.get("object")) for e in episodes)
    lines.append("  objects: " + ", ".join(f"{k} x{v}" for k, v in sorted(objects.items())))
    sources = Counter(str(e.meta.get("source", "?")) for e in episodes)
    lines.append("  sources: " + ", ".join(f"{k} x{v}" for k, v in sorted(sources.items())))
    return "\n".join(lines)
