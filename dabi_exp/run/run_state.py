"""What to do in a run dir that already holds a run: skip it, resume it, or refuse.

Rerunning a multirun with the same ``hydra.sweep.dir`` (after a kill, an OOM, a cluster
preemption) lands every job in the dir it had before. With ``resume: auto`` (the default) a job
whose ``eval/results.json`` exists for the same config is skipped, one with a checkpoint resumes
from it, and a dir that holds a *different* experiment is refused, naming the keys that differ,
instead of mixing two experiments under one label. ``resume: true`` is the same; ``resume: false``
always trains from scratch (and overwrites).
"""

from __future__ import annotations

import logging
from pathlib import Path
from typing import Any

import yaml
from omegaconf import DictConfig, OmegaConf

from dabi_exp.tasks.seam import with_current_paths

log = logging.getLogger(__name__)

CONFIG_NAME = "config_resolved.yaml"
# Keys that say how a job runs, not what it computes (never compared).
# trainer.checkpoint_every_n_steps: resume is bit-exact, so the cadence changes no number.
RUNTIME_KEYS = ("resume", "threads", "record_workers", "cache_dir", "data.num_workers", "trainer.enable_progress_bar",
                "trainer.progress_refresh_rate", "trainer.checkpoint_every_n_steps", "logger")
# Keys a resumed run may change: train longer, evaluate differently (compared for skipping only).
RESUMABLE_KEYS = ("trainer.max_steps", "trainer.epochs", "eval")
# What the run recorded after training (pipeline.record_training_run), not configuration.
RECORD_KEYS = ("training_run",)

FRESH, RESUME, SKIP = "fresh", "resume", "skip"


def _flatten(node: Any, prefix: str = "") -> dict[str, Any]:
    if isinstance(node, dict):
        out: dict[str, Any] = {}
        for k, v in node.items():
            out.update(_flatten(v, f"{prefix}{k}."))
        return out if out or not prefix else {prefix[:-1]: {}}
    return {prefix[:-1]: node}


def _ignored(key: str, ignore: tuple[str, ...]) -> bool:
    return any(key == i or key.startswith(i + ".") for i in ignore)


def config_differences(old: dict, new: dict, ignore: tuple[str, ...] = (), only_shared: bool = False) -> list[str]:
    """``key: old -> new`` for every dotted key whose value differs (or exists on one side only;
    with ``only_shared``, keys on one side only are left out)."""
    a, b = _flatten(old), _flatten(new)
    missing = object()
    out = []
    for key in sorted(set(a) & set(b) if only_shared else set(a) | set(b)):
        if _ignored(key, ignore):
            continue
        va, vb = a.get(key, missing), b.get(key, missing)
        if va != vb:
            show = lambda v: "(absent)" if v is missing else repr(v)  # noqa: E731
            out.append(f"{key}: {show(va)} -> {show(vb)}")
    return out


def resume_mode(value: Any) -> str:
    if value in (True, "true", "True"):
        return "true"
    if value in (False, "false", "False"):
        return "false"
    if value in ("auto", None):
        return "auto"
    raise ValueError(f"resume must be auto, true or false, got {value!r}")


def plan_run(cfg: DictConfig, run_dir: str | Path) -> str:
    """:data:`FRESH`, :data:`RESUME` or :data:`SKIP` for ``cfg`` in ``run_dir``; raises
    ValueError naming the differing keys when the dir holds another experiment."""
    from dabi_exp.formats.results import RESULTS_RELPATH

    mode = resume_mode(cfg.get("resume", "auto"))
    run_dir = Path(run_dir)
    saved = run_dir / CONFIG_NAME
    if mode == "false" or not saved.is_file():
        return FRESH
    try:
        old = yaml.safe_load(saved.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, yaml.YAMLError) as e:
        raise ValueError(f"{saved}: cannot read the run's config to compare ({e}); use a new run dir "
                         "or resume=false to overwrite") from None
    if not isinstance(old, dict):
        raise ValueError(f"{saved}: not a config mapping; use a new run dir or resume=false")
    old = with_current_paths(old)  # a run dir from before Put-in-Drawer's move names its old paths
    new = OmegaConf.to_container(cfg, resolve=True)
    # keys one side lacks come from a code update (a new option with its default, a removed one):
    # not a different experiment, but said
    one_sided = sorted(set(config_differences(old, new, RUNTIME_KEYS + RECORD_KEYS)) -
                       set(config_differences(old, new, RUNTIME_KEYS + RECORD_KEYS, only_shared=True)))
    if one_sided:
        log.warning("%s: key(s) on one side only (the code changed since it ran), taken as now: %s",
                    saved, "; ".join(one_sided))
    differ = config_differences(old, new, RUNTIME_KEYS + RESUMABLE_KEYS + RECORD_KEYS, only_shared=True)
    if differ:
        raise ValueError(
            f"{run_dir} holds another experiment: {len(differ)} key(s) differ from its {CONFIG_NAME}: "
            + "; ".join(differ) + ". Use another run dir (hydra.run.dir / hydra.sweep.dir), or resume=false "
            "to train from scratch over it")
    same = not config_differences(old, new, RUNTIME_KEYS + RECORD_KEYS, only_shared=True)
    if same and (run_dir / RESULTS_RELPATH).is_file():
        return SKIP
    return RESUME
