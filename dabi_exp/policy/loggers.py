"""The ``logger`` key: which Lightning loggers run beside the contract ``metrics.csv``.

``logger: [csv, tensorboard]`` -- ``csv`` (the run dir's ``metrics.csv``) is always written, the
other entries add to it. A name picks a logger whose files stay in the run dir, offline:

- ``tensorboard``: ``<run dir>/tensorboard/`` (``tensorboard --logdir <run dir>``), extra ``tensorboard``;
- ``wandb``: Weights & Biases in offline mode under ``<run dir>/wandb/`` (``wandb sync`` uploads it),
  extra ``wandb``;
- ``mlflow``: a file store at ``<run dir>/mlruns/`` (``mlflow ui --backend-store-uri ...``), extra ``mlflow``.

An entry may also be a mapping with ``_target_`` (any Lightning logger) for other settings, e.g.
``{_target_: lightning.pytorch.loggers.WandbLogger, project: dabi, offline: false}``; its
``save_dir`` defaults to the run dir.
"""

from __future__ import annotations

import importlib.util
from pathlib import Path

from hydra.utils import instantiate
from omegaconf import DictConfig, ListConfig, OmegaConf

NAMES = ("csv", "tensorboard", "wandb", "mlflow")
_NEEDS = {"tensorboard": ("tensorboard", "tensorboard"), "wandb": ("wandb", "wandb"),
          "mlflow": ("mlflow", "mlflow")}  # name -> (module to import, pip extra)


def _entries(spec) -> list:
    if spec is None:
        return []
    if isinstance(spec, (DictConfig, ListConfig)):
        spec = OmegaConf.to_container(spec, resolve=True)
    return spec if isinstance(spec, list) else [spec]


def check_logger_spec(spec) -> None:
    """Refuse unknown names, mappings without ``_target_`` and missing packages, before any work."""
    for i, entry in enumerate(_entries(spec)):
        if isinstance(entry, dict):
            if "_target_" not in entry:
                raise ValueError(f"logger[{i}]: a mapping entry needs _target_ (a Lightning logger class)")
            continue
        if entry not in NAMES:
            raise ValueError(f"logger[{i}]: unknown logger {entry!r}; use one of {list(NAMES)} or a "
                             f"mapping with _target_")
        if entry in _NEEDS:
            module, extra = _NEEDS[entry]
            if importlib.util.find_spec(module) is None:
                raise ValueError(f"logger[{i}]: {entry!r} needs the {module} package: "
                                 f"pip install 'dabi-exp[{extra}]'")


def _named(name: str, run_dir: Path, run_name: str):
    from lightning.pytorch import loggers

    if name == "tensorboard":
        # version="" keeps one directory per run dir, so a resumed run appends to the same curves
        return loggers.TensorBoardLogger(save_dir=str(run_dir), name="tensorboard", version="",
                                         default_hp_metric=False)
    if name == "wandb":
        return loggers.WandbLogger(save_dir=str(run_dir), name=run_name, offline=True)
    return loggers.MLFlowLogger(experiment_name="dabi-exp", run_name=run_name,
                                tracking_uri=f"file:{(run_dir / 'mlruns').resolve()}")


def build_loggers(spec, run_dir: Path, run_name: str | None = None) -> list:
    """Loggers for ``spec`` (the ``logger`` config: None, a name, or a list) other than ``csv``."""
    check_logger_spec(spec)
    entries = _entries(spec)
    run_dir = Path(run_dir)
    run_name = run_name or run_dir.name
    out, seen = [], set()
    for entry in entries:
        if isinstance(entry, dict):
            out.append(instantiate({"save_dir": str(run_dir), **entry}))
            continue
        if entry == "csv" or entry in seen:
            continue  # metrics.csv is always written
        seen.add(entry)
        out.append(_named(entry, run_dir, run_name))
    return out
