"""A task: which objects a policy is evaluated on, the stages a trial is scored by (in order), and
the env that rolls a policy out.

A task is one YAML file in the ``task`` config group (``conf/task/<name>.yaml``; ``task=put_in_drawer``
is the default), like an augmenter: a user's task lives in their own package (the env class) and
their own config dir (the YAML, found through ``hydra.searchpath``)::

    name: stack_cubes
    stages: [reach, grasp, stack]            # in order; a trial's stages are cumulative
    objects: {red_cube: {trained: true}, blue_cube: {trained: false, label: Blue cube}}
    paper_table: null                        # or a dotted path to {method: {object: {stage: %}}}
    env: {_target_: my_pkg.envs.StackEnv}    # a TaskEnv subclass, built as cls(source_cfg=..., **rest)
    sim:                                     # null: no simulator records demos (source=real only)
      recorder: my_pkg.sim.record_demos      # (source_cfg, out_dir, progress) -> writes a recording
      placements: my_pkg.sim.placement       # null, or (source_cfg, seed, scale) -> dict for results
      footprint: null                        # or (source_cfg, object) -> {"cameras": ...} (record, probe)

The results of every run name their task, stages and objects (``results.json``), so the reports
need nothing but the results files.
"""

from __future__ import annotations

import abc
import functools
import re
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

_NAME = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*$")


class TaskEnv(abc.ABC):
    """What an evaluation needs from a task's env (the evaluator and rollout use nothing else).

    ``reset(object_name, seed)`` returns the first observation; ``step(action)`` runs one camera
    period with ``action`` (float32[15], the predicted leader angle/velocity/torque) as the
    reference and returns ``(observation, {stage: bool})`` (stages reached so far), one camera
    period (``1 / camera_hz`` s) later. An
    observation has ``images`` (camera name -> uint8[H, W, 3]), ``state`` (float32[15]) and ``t``
    (seconds since reset). ``joint_limits`` are the (lower, upper) bounds of the 5 angle channels
    a reference may use.
    """

    camera_names: tuple[str, ...] = ()
    camera_hz: float  # step() calls per second of env time (the policy's query rate)
    joint_limits: tuple[Any, Any]
    # The source kinds (source.kind) whose config the env is built from; None = any (the env needs
    # nothing from it). A policy trained on another kind is rolled out with eval.env_source.
    source_kinds: tuple[str, ...] | None = None

    @abc.abstractmethod
    def reset(self, object_name: str, seed: int): ...

    @abc.abstractmethod
    def step(self, action): ...

    def close(self) -> None:
        pass

    def __enter__(self):
        return self

    def __exit__(self, *exc) -> None:
        self.close()


@dataclass(frozen=True)
class TaskObject:
    name: str
    trained: bool  # part of the training demonstrations (the table's trained / untrained groups)
    label: str  # as printed in tables


SIM_HOOKS = ("recorder", "placements", "footprint")

# Put-in-Drawer's sim lived in dabi_exp/source/sim before it became a task package: the task configs
# saved in older run dirs name these paths, and their runs still evaluate, record and resume
# (conf/task/put_in_drawer.yaml names the package's paths).
MOVED_PATHS = {
    "dabi_exp.source.sim.env.PutInDrawerEnv": "dabi_exp.tasks.put_in_drawer.env.PutInDrawerEnv",
    "dabi_exp.source.sim.recorder.record_sim_dataset": "dabi_exp.tasks.put_in_drawer.recorder.record_sim_dataset",
    "dabi_exp.source.sim.placement.trial_placement": "dabi_exp.tasks.put_in_drawer.placement.trial_placement",
    "dabi_exp.source.sim.footprint.pixel_footprint": "dabi_exp.tasks.put_in_drawer.footprint.pixel_footprint",
}


def with_current_paths(run_cfg: dict) -> dict:
    """A run's saved config (a plain dict) with the task hooks an older run dir names under their
    old paths (MOVED_PATHS) written as today's, so comparing it with today's config (a resume)
    sees the same experiment. Other keys are left as they are."""
    task = run_cfg.get("task") if isinstance(run_cfg, dict) else None
    if not isinstance(task, dict):
        return run_cfg
    task = dict(task)
    env = task.get("env")
    if isinstance(env, dict) and env.get("_target_") in MOVED_PATHS:
        task["env"] = {**env, "_target_": MOVED_PATHS[env["_target_"]]}
    sim = task.get("sim")
    if isinstance(sim, dict):
        task["sim"] = {hook: MOVED_PATHS.get(path, path) if isinstance(path, str) else path
                       for hook, path in sim.items()}
    return {**run_cfg, "task": task}


# Results files and recordings that name no task were written before tasks were configurable: they
# are all this task's.
LEGACY_TASK = "put_in_drawer"
# Recorders whose demos keep the cache key they had before tasks brought recorders of their own
# (Put-in-Drawer's): the key names any other task's recorder.
UNKEYED_RECORDERS = frozenset({"dabi_exp.tasks.put_in_drawer.recorder.record_sim_dataset"})


def import_dotted(path: str, key: str) -> Any:
    """The object a dotted path (``pkg.module.name``) names; ValueError naming ``key`` otherwise."""
    import importlib

    path = MOVED_PATHS.get(str(path), path)  # a hook path handed on as text (recording workers)
    module, _, attr = str(path).rpartition(".")
    try:
        return getattr(importlib.import_module(module), attr)
    except (ImportError, AttributeError, ValueError) as e:
        raise ValueError(f"{key}={path!r}: cannot import it ({e})") from None


@dataclass(frozen=True)
class Task:
    name: str
    stages: tuple[str, ...]
    objects: dict[str, TaskObject]  # in table order
    paper_table: str | None = None
    title: str = ""  # as printed above tables; default: the name
    env: Mapping | None = field(default=None, compare=False)  # the env's config (_target_ + kwargs)
    # the task's simulator, dotted paths by hook (SIM_HOOKS); None: no simulator records its demos
    sim: Mapping | None = field(default=None, compare=False)

    @property
    def object_names(self) -> list[str]:
        return list(self.objects)

    @classmethod
    def from_cfg(cls, cfg: Mapping, key: str = "task") -> Task:
        """Validate a task config; every error names ``key.<field>`` and what is wrong."""
        from omegaconf import DictConfig, OmegaConf

        if isinstance(cfg, DictConfig):
            cfg = OmegaConf.to_container(cfg, resolve=True)
        if not isinstance(cfg, Mapping):
            raise ValueError(f"{key}: expected a mapping (name, stages, objects, env), got {cfg!r}")
        name = cfg.get("name")
        if not isinstance(name, str) or not _NAME.match(name):
            raise ValueError(f"{key}.name must be an identifier-like string, got {name!r}")
        stages = cfg.get("stages")
        if not isinstance(stages, (list, tuple)) or not stages:
            raise ValueError(f"{key}.stages must be a non-empty list of stage names, got {stages!r}")
        for s in stages:
            if not isinstance(s, str) or not _NAME.match(s) or s in ("total", "trials"):
                raise ValueError(f"{key}.stages: {s!r} is not a usable stage name (identifier-like, "
                                 "not 'total' or 'trials', which are table columns)")
        if len(set(stages)) != len(stages):
            raise ValueError(f"{key}.stages has duplicates: {list(stages)}")
        objects = cfg.get("objects")
        if not isinstance(objects, Mapping) or not objects:
            raise ValueError(f"{key}.objects must map object names to {{trained: bool}}, got {objects!r}")
        objs: dict[str, TaskObject] = {}
        for obj, spec in objects.items():
            where = f"{key}.objects.{obj}"
            if not isinstance(obj, str) or not obj:
                raise ValueError(f"{key}.objects: object names must be non-empty strings, got {obj!r}")
            spec = spec if spec is not None else {}
            if not isinstance(spec, Mapping) or not isinstance(spec.get("trained"), bool):
                raise ValueError(f"{where}.trained must be true or false, got {spec!r}")
            label = spec.get("label", obj.replace("_", " ").capitalize())
            if not isinstance(label, str):
                raise ValueError(f"{where}.label must be a string, got {label!r}")
            objs[obj] = TaskObject(obj, spec["trained"], label)
        paper = cfg.get("paper_table")
        if paper is not None and not isinstance(paper, str):
            raise ValueError(f"{key}.paper_table must be null or a dotted path, got {paper!r}")
        title = cfg.get("title") or name
        if not isinstance(title, str):
            raise ValueError(f"{key}.title must be a string, got {title!r}")
        env = cfg.get("env")
        if env is not None and not (isinstance(env, Mapping) and isinstance(env.get("_target_"), str)):
            raise ValueError(f"{key}.env must be null (nothing to roll out) or hold a _target_ "
                             f"(a dabi_exp.tasks.seam.TaskEnv subclass), got {env!r}")
        if env is not None and env["_target_"] in MOVED_PATHS:  # an older run's saved task config
            from omegaconf import OmegaConf

            env = OmegaConf.create({**OmegaConf.to_container(OmegaConf.create(dict(env))),
                                    "_target_": MOVED_PATHS[env["_target_"]]})
        # a config without the key predates the hooks (an older run's config_resolved.yaml): a
        # packaged task of that name lends its simulator; `sim: null` says there is none
        sim = cfg["sim"] if "sim" in cfg else _packaged_sim(name)
        if sim is not None:
            if not isinstance(sim, Mapping) or not isinstance(sim.get("recorder"), str):
                raise ValueError(f"{key}.sim must be null (no simulator) or a mapping with recorder: a dotted "
                                 f"path to the function that records demos, got {sim!r}")
            unknown = sorted(set(sim) - set(SIM_HOOKS))
            if unknown:
                raise ValueError(f"{key}.sim: unknown key(s) {unknown}; the hooks are {list(SIM_HOOKS)}")
            for hook in SIM_HOOKS:
                if sim.get(hook) is not None and not isinstance(sim[hook], str):
                    raise ValueError(f"{key}.sim.{hook} must be null or a dotted path, got {sim[hook]!r}")
            sim = {hook: MOVED_PATHS.get(path, path) for hook, path in sim.items()}
        return cls(name, tuple(stages), objs, paper, title, env, dict(sim) if sim is not None else None)

    @property
    def recorder_cache_key(self) -> str | None:
        """What of the task's recorder goes into its demos' cache key (None: nothing)."""
        recorder = (self.sim or {}).get("recorder")
        return None if recorder is None or recorder in UNKEYED_RECORDERS else str(recorder)

    def check_objects(self, names: Iterable[str], where: str) -> list[str]:
        """Return ``names`` as a list, or raise naming ``where`` and the objects the task lacks."""
        names = list(names)
        unknown = [n for n in names if n not in self.objects]
        if unknown:
            raise ValueError(f"{where}: unknown object(s) {unknown} for task {self.name!r}; its objects "
                             f"are {self.object_names}")
        return names

    def env_class(self) -> type:
        """The env's class, resolved and type-checked without building anything."""
        from dabi_exp.util.targets import resolve_target

        if self.env is None:
            raise ValueError(f"task {self.name!r} has no env (task.env is null): nothing to roll out in")
        return resolve_target(self.env, TaskEnv, "task.env")

    def make_env(self, source_cfg) -> TaskEnv:
        """Build the env with ``source_cfg`` (the sim settings of the rollouts) and the rest of
        ``task.env`` as keyword arguments."""
        from dabi_exp.util.targets import instantiate_checked

        self.env_class()
        return instantiate_checked(self.env, TaskEnv, "task.env", source_cfg=source_cfg)

    def sim_hook(self, hook: str):
        """The callable ``task.sim.<hook>`` names, or None when the task has no such hook."""
        path = (self.sim or {}).get(hook)
        if path is None:
            return None
        fn = import_dotted(path, f"task.sim.{hook}")
        if not callable(fn):
            raise ValueError(f"task.sim.{hook}={path!r} is a {type(fn).__name__}, not a function")
        return fn

    def record_demos(self, source_cfg, out_dir: Path, progress: bool = True) -> None:
        """Record the demos of ``source_cfg`` (``source.kind=sim``) into ``out_dir`` with the task's
        simulator; ValueError when the task has none."""
        recorder = self.sim_hook("recorder")
        if recorder is None:
            raise ValueError(f"source.kind=sim: task {self.name!r} has no simulator (task.sim is null) to "
                             "record demos with; use source=real with recordings of it")
        recorder(source_cfg, out_dir, progress=progress)

    def placement(self, source_cfg, seed: int, scale: float) -> dict | None:
        """What results.json records of where trial ``seed`` puts things (None: nothing)."""
        fn = self.sim_hook("placements")
        return None if fn is None else fn(source_cfg, seed, scale)

    def footprint(self, source_cfg, object_name: str) -> dict | None:
        """How large the object appears to each camera (record, probe); None: the task has no such hook."""
        fn = self.sim_hook("footprint")
        return None if fn is None else fn(source_cfg, object_name)

    def results_fields(self) -> dict:
        """What every results.json of this task records about it (the reports read these)."""
        return {"task": self.name, "task_title": self.title, "stages": list(self.stages),
                "paper_table": self.paper_table}


def load_paper_table(path: str | None) -> dict | None:
    """``{method: {object: {stage|total: percent}}}`` from a dotted path (``pkg.module.NAME``)."""
    if not path:
        return None
    table = import_dotted(path, "paper_table")
    if not isinstance(table, Mapping):
        raise ValueError(f"paper_table={path!r} is a {type(table).__name__}, not a mapping")
    return table


def _packaged_sim(name: str) -> Mapping | None:
    from omegaconf import OmegaConf

    from dabi_exp.util.config_dir import CONF_DIR

    path = CONF_DIR / "task" / f"{name}.yaml"
    if not path.is_file():
        return None
    sim = OmegaConf.load(path).get("sim")
    return OmegaConf.to_container(sim, resolve=True) if sim is not None else None


def load_task(name: str = "put_in_drawer") -> Task:
    """A packaged task by name (``conf/task/<name>.yaml``), outside any Hydra app."""
    from omegaconf import OmegaConf

    from dabi_exp.util.config_dir import CONF_DIR

    path = CONF_DIR / "task" / f"{name}.yaml"
    if not path.is_file():
        raise ValueError(f"task={name}: no packaged task (looked for {path})")
    return Task.from_cfg(OmegaConf.load(path), key=f"task ({path})")


def known_trained(task_name: str, object_name: str) -> bool | None:
    """Whether ``object_name`` is one of the packaged task ``task_name``'s trained objects (None
    when that task is not packaged or does not list the object): the default of ``trained`` when a
    converted recording does not say."""
    try:
        task = load_task(task_name)
    except ValueError:
        return None
    obj = task.objects.get(object_name)
    return None if obj is None else obj.trained


@functools.lru_cache(maxsize=None)
def packaged_task(name: str) -> Task | None:
    """The packaged task ``name`` (read once), or None when none is packaged under that name."""
    try:
        return load_task(name)
    except ValueError:
        return None


def default_task() -> Task:
    """The task ``conf/config.yaml`` chooses by default (``task: put_in_drawer``), for callers
    without a run config (evaluate_checkpoint without ``task``, scripts)."""
    from omegaconf import OmegaConf

    from dabi_exp.util.config_dir import CONF_DIR

    for entry in OmegaConf.load(CONF_DIR / "config.yaml").get("defaults", []):
        if hasattr(entry, "get") and entry.get("task") is not None:
            return load_task(str(entry.get("task")))
    raise ValueError(f"{CONF_DIR / 'config.yaml'}: its defaults list chooses no task")


def env_source_cfg(source_cfg, eval_cfg):
    """The source config a task's env is built from: ``eval.env_source`` when set (a packaged
    source choice such as ``sim``, or a path to a source YAML), else the run's own source (so a
    sim-trained policy is rolled out in the sim it was trained in)."""
    from omegaconf import OmegaConf

    from dabi_exp.util.config_dir import CONF_DIR

    choice = eval_cfg.get("env_source") if eval_cfg is not None else None
    if choice is None:
        return source_cfg
    path = Path(str(choice)).expanduser()
    if path.suffix in (".yaml", ".yml"):
        if not path.is_file():
            raise ValueError(f"eval.env_source={choice}: no such file")
        return OmegaConf.load(path)
    packaged = CONF_DIR / "source" / f"{choice}.yaml"
    if not packaged.is_file():
        raise ValueError(f"eval.env_source={choice}: neither a YAML file nor a packaged source choice "
                         f"(sim, real)")
    return OmegaConf.load(packaged)


def check_env_source(task: Task, source_cfg) -> None:
    """Fail before any work when the task's env can't be built from ``source_cfg``'s kind."""
    cls = task.env_class()
    kinds = getattr(cls, "source_kinds", None)
    kind = source_cfg.get("kind") if source_cfg is not None else None
    if kinds is not None and kind not in kinds:
        raise ValueError(
            f"task {task.name!r}: its env {cls.__qualname__} is built from a source of kind "
            f"{' or '.join(kinds)}, but the rollouts would get source.kind={kind}: set "
            f"eval.env_source (e.g. eval.env_source=sim, or a path to a source YAML) or eval.enabled=false")


def describe_footprint(fp: dict) -> str:
    """The text of a ``task.sim.footprint`` result: ``{"object", "image": [h, w],
    "placement_range_m", "cameras": {camera: {"object_px", "placement_shift_px", "in_view"}}}``."""
    lines = [(f"pixel footprint of {fp['object']} at {fp['image'][0]}x{fp['image'][1]} "
             f"(placements +-{fp['placement_range_m'] * 100:g} cm):")]
    for cam, v in fp["cameras"].items():
        size = "out of view" if v["object_px"] is None else f"{v['object_px']:.1f} px wide"
        shift = "" if v["placement_shift_px"] is None else f", placement moves it up to {v['placement_shift_px']:.1f} px"
        lines.append(f"  {cam}: {size}{shift} (in view at {v['in_view']} placements)")
    return "\n".join(lines)
