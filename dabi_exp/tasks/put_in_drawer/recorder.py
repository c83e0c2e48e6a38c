"""Record the ``source=sim`` demonstrations into a dataset directory (docs/design.md §3 format)."""

from __future__ import annotations

from pathlib import Path

from dabi_exp.formats.recording import CameraStream, Episode
from dabi_exp.source.sim.config import as_cfg
from dabi_exp.source.sim.demos import DemoResult, record_demo_dataset

from .config import check_source_cfg
from .objects import OBJECTS, STAGES
from .scene import CAMERA_NAMES
from .teleop import Teleop


def to_episode(result: DemoResult, attempt: int, demo_index: int) -> Episode:
    cams = {c: CameraStream(result.frame_t[c], result.frames[c]) for c in CAMERA_NAMES}
    meta = {
        "object": result.object_name,
        "trained": OBJECTS[result.object_name].trained,
        "source": "sim",
        "seed": result.seed,
        "stages": {s: bool(result.stages[s]) for s in STAGES},
        "attempt": attempt,
        "demo_index": demo_index,
        "operator": "scripted",
        "torque": "RFOB reaction-torque estimate (N m; gripper N), applied-to-surroundings sign",
        **result.info,
    }
    return Episode(result.robot_t, result.leader, result.follower, cams, meta)


def record_sim_dataset(source_cfg, root: Path, progress: bool = True) -> list[Path]:
    """Put-in-Drawer's recorder (``task.sim.recorder``): its scripted operator's demos of every
    object, as :func:`record_demo_dataset` records them."""
    source_cfg = as_cfg(source_cfg)
    check_source_cfg(source_cfg)
    rig = Teleop(source_cfg)

    def attempt_demo(name: str, seed: int, demo_index: int, attempt: int):
        result = rig.run(name, seed, render=True)
        missed = None if result.success else \
            f"missed stage '{next(s for s in STAGES if not result.stages[s])}'"
        return to_episode(result, attempt, demo_index), missed

    return record_demo_dataset(rig, source_cfg, root, "put_in_drawer", OBJECTS, attempt_demo, "sim demo", progress)


record_sim_dataset.parallel_by_object = True  # built on record_demo_dataset: shares of objects merge exactly
