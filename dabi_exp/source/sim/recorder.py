"""Record the ``source=sim`` demonstrations into a dataset directory (docs/design.md §3 format)."""

from __future__ import annotations

import logging
from pathlib import Path

import numpy as np
from tqdm import tqdm

from dabi_exp.tasks.put_in_drawer.objects import OBJECTS, STAGES
from dabi_exp.formats.recording import CameraStream, Episode, save_episode, write_dataset_info

from .config import as_cfg, check_source_cfg
from .scene import CAMERA_NAMES
from .teleop import DemoResult, Teleop

log = logging.getLogger(__name__)


class SimRecordingError(RuntimeError):
    """The scripted operator could not complete a demo within ``source.max_attempts`` seeds."""


def demo_seed(base_seed: int, object_index: int, demo_index: int, attempt: int) -> int:
    """Seed of one demo attempt: a hash of (source.seed, object index, demo index, attempt)."""
    ss = np.random.SeedSequence([int(base_seed), int(object_index), int(demo_index), int(attempt)])
    return int(ss.generate_state(1, np.uint32)[0] & 0x7FFFFFFF)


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
    """Write ``dataset.yaml`` and ``episode_%04d`` for every object x demo into ``root``.

    A demo that misses a stage is discarded and re-recorded with the next attempt's seed (logged);
    after ``source.max_attempts`` failures a :class:`SimRecordingError` names the object.
    """
    source_cfg = as_cfg(source_cfg)
    check_source_cfg(source_cfg)
    root = Path(root)
    root.mkdir(parents=True, exist_ok=True)
    hz = float(source_cfg.camera_hz)
    write_dataset_info(root, robot_hz=float(source_cfg.robot_hz), cameras={c: hz for c in CAMERA_NAMES},
                       task="put_in_drawer", source="sim", simulator="pybullet",
                       image={"height": int(source_cfg.image.height), "width": int(source_cfg.image.width)})
    objects = list(source_cfg.objects)
    n_demos = int(source_cfg.demos_per_object)
    rig = Teleop(source_cfg)
    paths: list[Path] = []
    bar = tqdm(total=len(objects) * n_demos, desc="recording sim demos", disable=not progress, unit="demo")
    try:
        for oi, name in enumerate(objects):
            obj_index = list(OBJECTS).index(name)  # stable across different `objects` lists
            for di in range(n_demos):
                for attempt in range(int(source_cfg.max_attempts)):
                    seed = demo_seed(source_cfg.seed, obj_index, di, attempt)
                    result = rig.run(name, seed, render=True)
                    if result.success:
                        break
                    missed = next(s for s in STAGES if not result.stages[s])
                    msg = (f"sim demo {name} #{di} (seed {seed}) missed stage '{missed}'; "
                           f"discarded, retrying with the next seed")
                    log.warning(msg)  # (Hydra apps show it on the console and in the job log)
                else:
                    raise SimRecordingError(
                        f"scripted operator failed {source_cfg.max_attempts} attempts for object {name!r} "
                        f"demo {di} (source.seed={source_cfg.seed}); raise source.max_attempts or check the scene")
                path = root / f"episode_{len(paths):04d}"
                save_episode(to_episode(result, attempt, di), path,
                             image_format=str(source_cfg.get("image_format", "png")))
                paths.append(path)
                bar.update(1)
    finally:
        bar.close()
        rig.close()
    return paths
