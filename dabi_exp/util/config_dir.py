"""Where the Hydra configs of every app are: the top-level ``conf/`` of a clone, or the copy an
installed wheel carries as ``dabi_exp/conf`` (setup.py maps ``conf/`` there), so an app runs from
any directory either way. :func:`compose_config` composes them outside an app (tests, notebooks,
benchmarks): config groups use ``defaults`` inheritance, so a group file is not a whole config by
itself and should be composed rather than read with ``OmegaConf.load``."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

_PACKAGE = Path(__file__).resolve().parents[1]  # dabi_exp/


def _find_conf_dir() -> Path:
    for candidate in (_PACKAGE / "conf", _PACKAGE.parent / "conf"):  # wheel, then clone
        if (candidate / "config.yaml").is_file():
            return candidate
    raise FileNotFoundError(f"dabi_exp: no config tree (conf/config.yaml) in {_PACKAGE / 'conf'} (an "
                            f"installed wheel) or {_PACKAGE.parent / 'conf'} (a clone); reinstall the package")


CONF_DIR = _find_conf_dir()


def compose_config(name: str = "config", overrides: Sequence[str] = (), hydra: bool = False):
    """Compose the config ``name`` with ``overrides`` (Hydra syntax); ``hydra=True`` keeps the
    ``hydra`` node (needed to resolve ``${hydra:...}`` interpolations such as ``method``)."""
    from hydra import compose, initialize_config_dir
    from hydra.core.global_hydra import GlobalHydra

    GlobalHydra.instance().clear()
    with initialize_config_dir(config_dir=str(CONF_DIR), version_base="1.3"):
        return compose(name, overrides=list(overrides), return_hydra_config=hydra)
