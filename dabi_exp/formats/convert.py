"""Data in and out: other formats <-> dabi recordings (``python -m dabi_exp.convert``).

``input`` says where the data comes from (``ros2`` bags, a ``lerobot`` dataset, or a ``dabi``
recording), ``output`` what is written to ``output.root`` (a ``dabi`` recording or a ``lerobot``
v3.0 dataset). Every conversion is built in a hidden sibling directory and renamed onto
``output.root`` only when complete, so a failure leaves ``output.root`` absent (or as empty as it
was) and the error names the bag, topic or file at fault.
"""

from __future__ import annotations

import shutil
import tempfile
import time
from contextlib import contextmanager
from pathlib import Path

from dabi_exp.formats.lerobot_export import export_lerobot
from dabi_exp.formats.lerobot_import import import_lerobot
from dabi_exp.formats.recording import RecordingError, load_dataset, write_dataset_info
from dabi_exp.formats.ros2 import (
    ConvertError,
    Ros2Options,
    dataset_rates,
    describe,
    find_bags,
    read_bag,
    write_bag_episode,
)
from dabi_exp.util.atomic_io import atomic_directory

__all__ = ["ConvertError", "convert", "staged_directory"]


@contextmanager
def staged_directory(root: Path):
    """Yield an empty temp directory beside ``root``; on success it becomes ``root``.

    ``root`` may be absent or an empty directory; anything else is refused before work starts.
    """
    root = Path(root)
    if root.exists() and (not root.is_dir() or any(root.iterdir())):
        raise ConvertError(f"output.root {root}: exists and is not empty; give a new or empty directory")
    with atomic_directory(root) as stage:  # an existing empty root is replaced by the rename
        yield stage


def _ros2_to_recording(cfg, dest: Path) -> list[str]:
    opts = Ros2Options.from_cfg(cfg.input)
    bags = find_bags(opts.path)
    lines = [f"input=ros2: {len(bags)} bag(s) under {opts.path} (stamps: {opts.stamp})"]
    episodes = []
    for i, bag in enumerate(bags):
        ep = read_bag(bag, opts)
        write_bag_episode(ep, dest / f"episode_{i:04d}", video=bool(cfg.output.get("video", False)))
        lines.append("  " + describe(ep))
        episodes.append(ep)
        # Keep only what the summary and the rates need: the frames are on disk now.
        ep.frames = {}
    robot_hz, cams = dataset_rates(episodes, list(opts.cameras))
    write_dataset_info(dest, robot_hz=robot_hz, cameras=cams, joints=opts.follower_joints or opts.joints,
                       task=opts.task, converted_from="ros2")
    try:  # the loader's checks (rates, sizes, spans) and its decoded-frame cache
        load_dataset(dest)
    except RecordingError as e:
        rel = str(e).replace(str(dest), "<output>")
        raise ConvertError(f"input=ros2: the converted episodes fail the recording checks: {rel} "
                           f"(episode_NNNN is the NNNN-th bag of {[b.name for b in bags]})") from None
    lines.append(f"  dataset: robot {robot_hz:g} Hz, cameras "
                 + ", ".join(f"{n} {hz:g} Hz" for n, hz in cams.items()))
    return lines


def _lerobot_to_recording(cfg, dest: Path) -> list[str]:
    return import_lerobot(cfg.input, dest)


def _recording_to_lerobot(cfg, recording: Path, dest: Path) -> list[str]:
    return export_lerobot(recording, dest, cfg.output, cfg.export, cfg.export.get("window"))


_READERS = {"ros2": _ros2_to_recording, "lerobot": _lerobot_to_recording}


def convert(cfg) -> str:
    """Run one conversion per ``cfg.input`` / ``cfg.output``; returns the printed summary."""
    start = time.perf_counter()
    in_kind = str(cfg.input.get("kind"))
    out_kind = str(cfg.output.get("kind"))
    if cfg.output.get("root") in (None, "", "???"):
        raise ConvertError("output.root is required: the directory to write")
    root = Path(str(cfg.output.root))
    if in_kind not in (*_READERS, "dabi"):
        raise ConvertError(f"input={in_kind}: unknown input kind (ros2, lerobot, dabi)")
    if out_kind not in ("dabi", "lerobot"):
        raise ConvertError(f"output={out_kind}: unknown output kind (dabi, lerobot)")
    if in_kind == "dabi" and out_kind == "dabi":
        raise ConvertError("input=dabi with output=dabi converts nothing: choose output=lerobot")
    with staged_directory(root) as stage:
        if out_kind == "dabi":
            lines = _READERS[in_kind](cfg, stage)
        elif in_kind == "dabi":
            lines = _recording_to_lerobot(cfg, Path(str(cfg.input.path)), stage)
        else:  # via a temporary dabi recording beside the stage, removed afterwards
            tmp = Path(tempfile.mkdtemp(dir=stage.parent, prefix=f".{root.name}.recording.", suffix=".tmp"))
            try:
                lines = _READERS[in_kind](cfg, tmp)
                lines += _recording_to_lerobot(cfg, tmp, stage)
            finally:
                shutil.rmtree(tmp, ignore_errors=True)
    lines.append(f"wrote output={out_kind} to {root} in {time.perf_counter() - start:.2f} s")
    return "\n".join(lines)
