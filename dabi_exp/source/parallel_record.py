"""Record a sim task's demos on several cores: each worker process records a share of the objects,
and the shares are merged into the one dataset a single process would have written.

Every demo's seed is a hash of (source.seed, the object's index in the task's catalogue, demo
index, attempt) and every demo starts from a reset scene, so which process records an object does
not change its demos: the merged dataset is byte-identical to a one-process recording (tested).
A sweep's first job records while the others wait on the cache lock, so giving that job every
core cuts the wait (40 Put-in-Drawer demos: ~6 min on one core).

The merge relies on what the shared recording loop does (``source.sim.demos.
record_demo_dataset``): ``episode_%04d`` in the order of ``source.objects`` x
``source.demos_per_object``, each with its object in ``meta.yaml``. So only a recorder that says
it is built on that loop (``recorder.parallel_by_object = True``) is run in parallel, and a merge
that finds anything else is refused with the way out (``record_workers=1``).
"""

from __future__ import annotations

import os
import shutil
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import yaml
from omegaconf import DictConfig, OmegaConf


def resolve_workers(requested, n_objects: int, cores: int | None = None) -> int:
    """``record_workers``: an int >= 1, or ``auto`` (the cores this process may use); never more
    workers than objects."""
    from dabi_exp.util.threads import machine_cores

    if requested in (None, "auto"):
        n = machine_cores() if cores is None else int(cores)
    elif isinstance(requested, bool) or not isinstance(requested, int) or requested < 1:
        raise ValueError(f"record_workers must be a whole number >= 1 or 'auto', got {requested!r}")
    else:
        n = requested
    return max(1, min(int(n), int(n_objects)))


PARALLEL_FLAG = "parallel_by_object"


def parallel_by_object(recorder, source_cfg) -> bool:
    """Whether ``recorder`` may record shares of ``source_cfg``'s objects in parallel: it says so
    (``recorder.parallel_by_object = True``, set by the recorders built on the shared loop) and the
    source lists objects and demos per object. Any other recorder runs in one process, as before."""
    return bool(getattr(recorder, PARALLEL_FLAG, False)) and bool(source_cfg.get("objects")) \
        and source_cfg.get("demos_per_object") is not None


def _record_share(recorder_path: str, source_yaml: str, objects: list[str], out: str) -> None:
    """Worker: record ``objects`` (a share of source.objects) into ``out``."""
    from dabi_exp.tasks.seam import import_dotted

    cfg = OmegaConf.create(source_yaml)
    cfg.objects = list(objects)
    import_dotted(recorder_path, "task.sim.recorder")(cfg, Path(out), progress=False)


def _episode_object(path: Path) -> str | None:
    meta = path / "meta.yaml"
    if not meta.is_file():
        return None
    return (yaml.safe_load(meta.read_text()) or {}).get("object")


def record_parallel(recorder_path: str, source_cfg: DictConfig, out_dir: Path, workers: int,
                    progress: bool = True, what: str = "sim demo") -> None:
    """Record ``source_cfg``'s demos into ``out_dir`` (empty) with ``workers`` processes."""
    out_dir = Path(out_dir)
    objects = [str(o) for o in source_cfg.objects]
    n_demos = int(source_cfg.demos_per_object)
    shares = [objects[i::workers] for i in range(workers)]
    parts = [out_dir / f".part{i}" for i in range(workers)]
    source_yaml = OmegaConf.to_yaml(source_cfg, resolve=True)
    from tqdm import tqdm

    bar = tqdm(total=len(objects) * n_demos, desc=f"recording {what}s ({workers} processes)",
               disable=not progress, unit="demo")
    # spawn, not fork: pybullet clients and torch's thread pools do not survive a fork
    import multiprocessing

    try:
        with ProcessPoolExecutor(workers, mp_context=multiprocessing.get_context("spawn")) as pool:
            futures = [pool.submit(_record_share, recorder_path, source_yaml, share, str(part))
                       for share, part in zip(shares, parts)]
            while not all(f.done() for f in futures):
                time.sleep(0.5)
                done = sum(len(list(p.glob("episode_*"))) for p in parts if p.is_dir())
                bar.update(max(0, done - bar.n))
            for f in futures:
                f.result()  # a worker's error surfaces here, naming its object
        bar.update(bar.total - bar.n)
    finally:
        bar.close()
    _merge(parts, shares, objects, n_demos, out_dir)


def _merge(parts: list[Path], shares: list[list[str]], objects: list[str], n_demos: int,
           out_dir: Path) -> None:
    for part, share in zip(parts, shares):
        episodes = sorted(p for p in part.glob("episode_*") if p.is_dir())
        other = sorted(p.name for p in part.iterdir() if p.name != "dataset.yaml" and p not in episodes)
        if other:
            raise RuntimeError(f"{part}: the recorder wrote {other} beside its episodes, which a merge "
                               "would lose: record with record_workers=1")
        if len(episodes) != len(share) * n_demos:
            raise RuntimeError(
                f"{part}: the recorder wrote {len(episodes)} episodes for {len(share)} objects x "
                f"{n_demos} demos; parallel recording needs one episode per object and demo, in "
                "order: record with record_workers=1")
        for j, path in enumerate(episodes):
            name = share[j // n_demos]
            if _episode_object(path) != name:
                raise RuntimeError(
                    f"{path}: meta.yaml names object {_episode_object(path)!r}, expected {name!r} "
                    "(episodes in source.objects x demos order); record with record_workers=1")
            index = objects.index(name) * n_demos + j % n_demos
            os.replace(path, out_dir / f"episode_{index:04d}")
    os.replace(parts[0] / "dataset.yaml", out_dir / "dataset.yaml")
    for part in parts:
        shutil.rmtree(part)
