"""What every sim task's demo recorder shares: one recorded demonstration (:class:`DemoResult`),
how well the pair tracked (:func:`tracking_error`, :func:`force_ratio`), the per-attempt demo seed
and the recording loop that writes a dataset directory (docs/design.md §3 format) with retries."""

from __future__ import annotations

import logging
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from tqdm import tqdm

from dabi_exp.formats.recording import save_episode, write_dataset_info

from .arm_scene import CAMERA_NAMES

log = logging.getLogger(__name__)


@dataclass
class DemoResult:
    robot_t: np.ndarray
    leader: np.ndarray  # float32[T, 15]
    follower: np.ndarray  # float32[T, 15]
    frame_t: dict[str, np.ndarray]  # name -> float64[F] timestamps (robot clock; per camera: jitter, drops)
    frames: dict[str, np.ndarray]  # name -> uint8[F, H, W, 3] (empty dict when not rendered)
    stages: dict[str, bool]
    seed: int
    object_name: str
    info: dict = field(default_factory=dict)

    @property
    def success(self) -> bool:
        return all(self.stages.values())


def tracking_error(leader: np.ndarray, follower: np.ndarray) -> float:
    """Mean |θ_l − θ_f| over the 4 arm joints (rad)."""
    return float(np.mean(np.abs(leader[:, :4] - follower[:, :4])))


def force_ratio(leader: np.ndarray, follower: np.ndarray, channels=slice(0, 5)) -> float:
    """‖τ_l + τ_f‖ / (‖τ_l‖ + ‖τ_f‖) over a demo (Frobenius norms); 0 = perfect action-reaction."""
    tl, tf = leader[:, 10:15][:, channels], follower[:, 10:15][:, channels]
    return float(np.linalg.norm(tl + tf) / (np.linalg.norm(tl) + np.linalg.norm(tf) + 1e-12))


class SimRecordingError(RuntimeError):
    """The scripted operator could not complete a demo within ``source.max_attempts`` seeds."""


def demo_seed(base_seed: int, object_index: int, demo_index: int, attempt: int) -> int:
    """Seed of one demo attempt: a hash of (source.seed, object index, demo index, attempt)."""
    ss = np.random.SeedSequence([int(base_seed), int(object_index), int(demo_index), int(attempt)])
    return int(ss.generate_state(1, np.uint32)[0] & 0x7FFFFFFF)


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
