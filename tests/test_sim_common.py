"""Shared helpers of the sim tests: the real conf/source/sim.yaml at CPU-test sizes."""

from omegaconf import OmegaConf

from dabi_exp.util.config_dir import CONF_DIR

CONF = CONF_DIR / "source" / "sim.yaml"


def sim_cfg(height: int = 24, width: int = 32, **overrides):
    cfg = OmegaConf.load(CONF)
    cfg.image.height, cfg.image.width = height, width
    for k, v in overrides.items():
        OmegaConf.update(cfg, k, v)
    return cfg
