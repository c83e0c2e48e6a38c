"""The fixed evaluation set: which seed (hence which placement and camera timing) each trial gets.

With ``eval.placement_seed`` set (the default), trial ``t`` of object ``o`` (its index in Table I's
order) gets seed ``eval.base_seed + 1_000_000 * placement_seed + 1000 * o + t``: the same set for
every method and every training seed, so methods and seeds are compared on identical placements,
and a different placement for every trial of every object (one lucky placement cannot lift a
blind method on all objects at once). With ``placement_seed: null`` the seed is
``base_seed + 1000 * seed + t`` for every object (the scheme of the tables recorded before the
fixed set).
Either way the seeds are >= ``base_seed`` = 2^31, above every demo seed (31-bit), so no trial
repeats a demo's placement. ``eval.placement_range`` (> 1) widens the placement ranges so that
some trials lie outside the range the demos were drawn from; each trial records its placement.
"""

from __future__ import annotations

from dataclasses import dataclass

from omegaconf import DictConfig

from dabi_exp.formats.recording import episode_dirs
from dabi_exp.tasks.seam import LEGACY_TASK, default_task, packaged_task


def check_placement_cfg(eval_cfg: DictConfig) -> None:
    ps = eval_cfg.get("placement_seed")
    if ps is not None and (isinstance(ps, bool) or int(ps) != ps or int(ps) < 0):
        raise ValueError(f"eval.placement_seed must be a non-negative integer or null, got {ps!r}")
    if not float(eval_cfg.get("placement_range", 1.0)) > 0:
        raise ValueError(f"eval.placement_range must be positive, got {eval_cfg.get('placement_range')}")
    scenes = str(eval_cfg.get("scenes", "fixed"))
    if scenes not in ("fixed", "demos"):
        raise ValueError(f"eval.scenes must be 'fixed' (the evaluation set) or 'demos' (the demos' own "
                         f"placements), got {scenes!r}")
    if int(eval_cfg.trials) > 1000:
        raise ValueError(f"eval.trials must be <= 1000 (trial seeds step by 1000), got {eval_cfg.trials}")


def trial_seed(eval_cfg: DictConfig, seed: int, trial: int, object_name: str | None = None) -> int:
    """Seed of evaluation trial ``trial`` of ``object_name`` for a run with training seed ``seed``."""
    ps = eval_cfg.get("placement_seed")
    if ps is None:
        return int(eval_cfg.base_seed) + 1000 * int(seed) + int(trial)
    return int(eval_cfg.base_seed) + 1_000_000 * int(ps) + 1000 * object_number(object_name) + int(trial)


def object_number(name: str | None) -> int:
    """Table I's order for the legacy task's objects (Put-in-Drawer's trial seeds predate tasks,
    stable whatever eval.objects lists); another task's object gets a stable number from its name."""
    import zlib

    if name is None:
        return 0
    names = packaged_task(LEGACY_TASK).object_names
    return names.index(name) if name in names else 100 + zlib.crc32(name.encode()) % 900


@dataclass(frozen=True)
class EvalTrial:
    object_name: str
    trial: int
    seed: int
    placement: dict | None  # object_xy, object_yaw, cabinet_xy (world m, rad), in_demo_range


def eval_objects(eval_cfg: DictConfig, task) -> list[str]:
    """``eval.objects`` checked against the task (a :class:`~dabi_exp.tasks.seam.Task`); null =
    every object of the task, in its order."""
    objects = eval_cfg.get("objects")
    return task.object_names if objects is None else task.check_objects(objects, "eval.objects")


def evaluation_set(source_cfg: DictConfig, eval_cfg: DictConfig, seed: int,
                   objects: list[str] | None = None, task=None) -> list[EvalTrial]:
    """Every (object, trial) of a run in order (``objects``, default ``eval.objects`` of the task,
    Put-in-Drawer when none is given), with its seed and the placement the task's
    ``sim.placements`` hook records for it (None for a task without one)."""
    task = task or default_task()
    scale = float(eval_cfg.get("placement_range", 1.0))
    if objects is None:
        objects = eval_objects(eval_cfg, task)
    out = []
    if str(eval_cfg.get("scenes", "fixed")) == "demos":
        # every demo of the listed objects, in episode order, at its own seed and placement range 1
        scenes = demo_scenes(eval_cfg.get("demo_recordings"))
        for name in objects:
            seeds = [s for o, s in scenes if o == name]
            for trial, s in enumerate(seeds):
                out.append(EvalTrial(str(name), trial, s, task.placement(source_cfg, s, 1.0)))
        return out
    for name in objects:
        for trial in range(int(eval_cfg.trials)):
            s = trial_seed(eval_cfg, seed, trial, str(name))
            out.append(EvalTrial(str(name), trial, s, task.placement(source_cfg, s, scale)))
    return out


def demo_scenes(recordings_root) -> list[tuple[str, int]]:
    """(object, seed) of every recorded demo under ``recordings_root``, in episode order: with
    ``eval.scenes=demos`` each one is a trial at placement range 1, the exact placement and camera
    timing of a demo the policy trained on (the in-distribution diagnostic)."""
    from pathlib import Path

    import yaml

    root = Path(str(recordings_root))
    dirs = episode_dirs(root) if root.is_dir() else []
    if not dirs:
        raise ValueError(f"eval.scenes=demos: no recorded demos under {root} (eval.demo_recordings)")
    out = []
    for d in dirs:
        meta = yaml.safe_load((d / "meta.yaml").read_text()) or {}
        if "object" not in meta or "seed" not in meta:
            raise ValueError(f"eval.scenes=demos: {d / 'meta.yaml'} has no object/seed (not a sim demo)")
        out.append((str(meta["object"]), int(meta["seed"])))
    return out


def check_oracle_supply(keys, placement: dict | None, task_name: str) -> None:
    """ValueError naming ``model.oracle_inputs`` unless every key is a number or a list of numbers
    in a trial's placement record (``placement``: what the task's ``sim.placements`` hook gives
    for a trial, the env's ``placement_record()`` at reset). Checked before any trial runs: the
    oracle state needs the true scene, which only a sim's trials have (a policy rolled out on a
    task without placements, or evaluated from recordings, has none)."""
    keys = list(keys or ())
    if not keys:
        return
    if placement is None:
        raise ValueError(f"model.oracle_inputs={keys}: the {task_name} evaluation cannot supply the true "
                         "values (its env source records no placement: the oracle state is a sim-only "
                         "diagnostic; evaluate with a sim source, e.g. eval.env_source)")
    missing = [k for k in keys if k not in placement]
    flags = [k for k in keys if isinstance(placement.get(k), bool)]
    if missing or flags:
        numeric = sorted(k for k, v in placement.items() if not isinstance(v, (bool, str)))
        raise ValueError(f"model.oracle_inputs: the {task_name} evaluation cannot supply "
                         f"{missing + flags}; a trial's placement holds {numeric}")
