"""An augmenter from its config name (``conf/augment/<name>.yaml``), for apps that pick one by a key
(``export.augment=dabi``, ``python -m dabi_exp.view --augment dabi``) rather than as their own
config group. The same YAML files the train app composes, found on the same search path, so a
user's augmenter (``hydra.searchpath``) works here too.
"""

from __future__ import annotations

from pathlib import Path

from hydra import compose, initialize_config_dir
from hydra.core.global_hydra import GlobalHydra
from hydra.errors import HydraException
from hydra.utils import instantiate
from omegaconf import DictConfig, OmegaConf

from dabi_exp.augment.base import AugmentConfigError, Augmenter

CONF_DIR = Path(__file__).resolve().parents[1] / "conf"


def augment_config(name: str, window: DictConfig | dict | None = None, key: str = "augment") -> DictConfig:
    """The resolved ``augment`` node of ``name`` with ``window`` overriding the window defaults."""
    overrides = [f"+augment={name}", "+window=default"]
    try:
        if GlobalHydra.instance().is_initialized():  # inside a Hydra app: its own search path
            cfg = compose(overrides=overrides)
        else:
            with initialize_config_dir(config_dir=str(CONF_DIR), version_base="1.3"):
                cfg = compose(overrides=overrides)
    except HydraException as e:
        raise AugmentConfigError(f"{key}={name}: no such augmenter config (conf/augment/{name}.yaml): "
                                 f"{str(e).splitlines()[0]}") from None
    if window is not None:  # the caller's window (its own window group, overrides applied)
        cfg.window = OmegaConf.merge(cfg.window, OmegaConf.create(OmegaConf.to_container(
            OmegaConf.create(window), resolve=True)))
    OmegaConf.resolve(cfg)  # the method's ${window.*} against that window
    return cfg.augment


def augmenter_by_name(name: str, window: DictConfig | dict | None = None, key: str = "augment") -> Augmenter:
    aug = instantiate(augment_config(name, window, key))
    if not hasattr(aug, "plans"):
        raise AugmentConfigError(f"{key}={name}: {type(aug).__name__} has no plans(robot_t, frame_t) method")
    return aug
