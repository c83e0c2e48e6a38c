"""Config access the sim engine and every sim task share."""

from __future__ import annotations


def as_cfg(cfg):
    """A DictConfig view of ``cfg`` (plain dicts welcome)."""
    from omegaconf import DictConfig, OmegaConf

    return cfg if isinstance(cfg, DictConfig) else OmegaConf.create(dict(cfg))
