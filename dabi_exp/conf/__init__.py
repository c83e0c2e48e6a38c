"""The packaged Hydra configs of every app (``config_path="conf"``), so an installed wheel runs
from any directory. :func:`compose_config` composes them outside an app (tests, notebooks,
benchmarks): config groups use ``defaults`` inheritance, so a group file is not a whole config
by itself and should be composed rather than read with ``OmegaConf.load``."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

CONF_DIR = Path(__file__).resolve().parent


def compose_config(name: str = "config", overrides: Sequence[str] = (), hydra: bool = False):
    """Compose the packaged config ``name`` with ``overrides`` (Hydra syntax); ``hydra=True`` keeps
    the ``hydra`` node (needed to resolve ``${hydra:...}`` interpolations such as ``method``)."""
    from hydra import compose, initialize_config_dir
    from hydra.core.global_hydra import GlobalHydra

    GlobalHydra.instance().clear()
    with initialize_config_dir(config_dir=str(CONF_DIR), version_base="1.3"):
        return compose(name, overrides=list(overrides), return_hydra_config=hydra)
