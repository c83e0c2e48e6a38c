"""Record the ``source=sim`` demonstrations into a dataset directory (docs/design.md §3 format)."""

from __future__ import annotations

import logging
from pathlib import Path

import numpy as np
from tqdm import tqdm

from dabi_exp.formats.recording import CameraStream, Episode, save_episode, write_dataset_info
from dabi_exp.tasks.put_in_drawer.objects import OBJECTS, STAGES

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


def record_demo_dataset(rig, source_cfg, root: Path, task: str, catalogue, attempt_demo, what: str,
                        progress: bool = True) -> list[Path]:
    """The recording loop every sim task shares: write ``dataset.yaml`` and ``episode_%04d`` for
    every ``source.objects`` x ``source.demos_per_object`` into ``root``, then close ``rig``.

    ``attempt_demo(name, seed, demo_index, attempt) -> (episode, missed)`` records one attempt;
    ``missed`` is None when it reached every stage, else what it missed (for the log). A missed
    demo is discarded and re-recorded with the next attempt's seed; after ``source.max_attempts``
    misses a :class:`SimRecordingError` names the object. Seeds come from the object's index in
    ``catalogue`` (all of the task's objects, in a fixed order), so they do not depend on which
    objects ``source.objects`` lists. ``what`` names the demos in the progress bar and messages.
    """
    root = Path(root)
    root.mkdir(parents=True, exist_ok=True)
    hz = float(source_cfg.camera_hz)
    write_dataset_info(root, robot_hz=float(source_cfg.robot_hz), cameras={c: hz for c in CAMERA_NAMES},
                       task=task, source="sim", simulator="pybullet",
                       image={"height": int(source_cfg.image.height), "width": int(source_cfg.image.width)})
    objects = list(source_cfg.objects)
    n_demos = int(source_cfg.demos_per_object)
    max_attempts = int(source_cfg.max_attempts)
    paths: list[Path] = []
    bar = tqdm(total=len(objects) * n_demos, desc=f"recording {what}s", disable=not progress, unit="demo")
    try:
        for name in objects:
            obj_index = list(catalogue).index(name)  # stable across different `objects` lists
            for di in range(n_demos):
                for attempt in range(max_attempts):
                    seed = demo_seed(source_cfg.seed, obj_index, di, attempt)
                    episode, missed = attempt_demo(name, seed, di, attempt)
                    if missed is None:
                        break
                    # (Hydra apps show it on the console and in the job log)
                    log.warning(f"{what} {name} #{di} (seed {seed}) {missed}; discarded, retrying with the next seed")
                else:
                    raise SimRecordingError(
                        f"scripted operator failed {max_attempts} attempts for object {name!r} {what} {di} "
                        f"(source.seed={source_cfg.seed}); raise source.max_attempts or check the scene")
                path = root / f"episode_{len(paths):04d}"
                save_episode(episode, path, image_format=str(source_cfg.get("image_format", "png")))
                paths.append(path)
                bar.update(1)
    finally:
        bar.close()
        rig.close()
    return paths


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
