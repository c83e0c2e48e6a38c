"""An augmenter from its config name (``conf/augment/<name>.yaml``), for apps that pick one by a key
(``export.augment=dabi``, ``python -m dabi_exp.view --augment dabi``) rather than as their own
config group. The same YAML files the train app composes, found on the same search path, so a
user's augmenter (``hydra.searchpath``) works here too.
"""

from __future__ import annotations

from pathlib import Path

from hydra import compose, initialize_config_dir
from hydra.core.global_hydra import GlobalHydra
from hydra.errors import HydraException, MissingConfigException
from hydra.utils import instantiate
from omegaconf import DictConfig, OmegaConf

from dabi_exp.augment.base import AugmentConfigError, Augmenter

def conf_dir() -> Path:
    """The config directory (``conf/``) holding ``augment/`` and ``window/``."""
    from dabi_exp.util.config_dir import CONF_DIR

    return CONF_DIR


def _compose_isolated(overrides: list[str]) -> DictConfig:
    """Compose from :func:`conf_dir` even inside a running Hydra app (whose global state is put back)."""
    gh = GlobalHydra.instance()
    saved = gh.hydra if gh.is_initialized() else None
    gh.clear()
    try:
        with initialize_config_dir(config_dir=str(conf_dir()), version_base="1.3"):
            return compose(overrides=overrides)
    finally:
        GlobalHydra.instance().clear()
        if saved is not None:
            GlobalHydra.instance().initialize(saved)


def _found(cfg) -> bool:
    return cfg is not None and isinstance(cfg.get("augment"), DictConfig) and \
        isinstance(cfg.get("window"), DictConfig)


def augment_config(name: str, window: DictConfig | dict | None = None, key: str = "augment") -> DictConfig:
    """The resolved ``augment`` node of ``name``; non-null entries of ``window`` (ratio, copies,
    stride, extra) override ``window/default.yaml``."""
    overrides = [f"+augment={name}", "+window=default"]
    try:
        cfg = None
        if GlobalHydra.instance().is_initialized():  # inside a Hydra app: its own search path first
            try:
                cfg = compose(overrides=overrides)
            except MissingConfigException:
                cfg = None
        if not _found(cfg):
            cfg = _compose_isolated(overrides)
    except HydraException as e:
        raise AugmentConfigError(f"{key}={name}: no such augmenter config (conf/augment/{name}.yaml): "
                                 f"{str(e).splitlines()[0]}") from None
    if not _found(cfg):
        # without an augment/ group on the search path, `+augment=x` only adds the string "x"
        raise AugmentConfigError(f"{key}={name}: no such augmenter config (conf/augment/{name}.yaml)")
    if window is not None:  # the caller's window parameters, where set
        given = OmegaConf.to_container(OmegaConf.create(window), resolve=True)
        cfg.window = OmegaConf.merge(cfg.window, {k: v for k, v in given.items() if v is not None})
    OmegaConf.resolve(cfg)  # the method's ${window.*} against that window
    return cfg.augment


def augmenter_by_name(name: str, window: DictConfig | dict | None = None, key: str = "augment") -> Augmenter:
    aug = instantiate(augment_config(name, window, key))
    if not hasattr(aug, "plans"):
        raise AugmentConfigError(f"{key}={name}: {type(aug).__name__} has no plans(robot_t, frame_t) method")
    return aug
