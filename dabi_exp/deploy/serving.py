"""Build a :class:`~dabi_exp.deploy.server.PolicyServer` from an app config: the checkpoint (its
SHA-256 sidecar checked), the rates the policy was trained at (the run's ``source``) and the
execution settings of the sim rollouts (the run's ``eval``, with this command's explicit
``eval.*`` overrides on top)."""

from __future__ import annotations

import logging
from pathlib import Path

from omegaconf import DictConfig, OmegaConf

from dabi_exp.policy.checkpoints import verify_checksum
from dabi_exp.policy.inference import load_policy
from dabi_exp.util.config_values import check_threads
from dabi_exp.util.threads import job_threads

from .execution import ExecutionSettings
from .server import PolicyServer, ServeSettings, policy_spec

log = logging.getLogger(__name__)
EXECUTION_KEYS = ("temporal_ensemble", "ensemble_m", "ensemble_last", "execute_k")


def run_config(checkpoint: Path) -> DictConfig | None:
    """The training run's config_resolved.yaml for ``<run>/checkpoints/x.ckpt``, if there is one."""
    run = checkpoint.parent.parent if checkpoint.parent.name == "checkpoints" else None
    path = None if run is None else run / "config_resolved.yaml"
    return OmegaConf.load(path) if path is not None and path.is_file() else None


def execution_of(cfg: DictConfig, trained: DictConfig | None, explicit: set[str]) -> ExecutionSettings:
    """The run's ensembling settings unless this command sets them (``eval.<key>=`` overrides)."""
    merged = OmegaConf.to_container(cfg.eval, resolve=True)
    run_eval = trained.get("eval") if trained is not None else None
    for key in EXECUTION_KEYS:
        if f"eval.{key}" not in explicit and run_eval is not None and key in run_eval:
            merged[key] = run_eval[key]
    return ExecutionSettings.from_eval_cfg(OmegaConf.create(merged))


def server_from_cfg(cfg: DictConfig, explicit: set[str] = frozenset()) -> PolicyServer:
    import torch

    check_threads(cfg.get("threads", "auto"))
    checkpoint = Path(str(cfg.checkpoint)).expanduser()
    if not checkpoint.is_file():
        raise ValueError(f"checkpoint={checkpoint}: no such file")
    corrupt = verify_checksum(checkpoint)
    if corrupt:
        raise ValueError(f"{checkpoint}: {corrupt}; not served (retrain, or restore the file)")
    torch.set_num_threads(job_threads(cfg.get("threads", "auto"), 1))
    trained = run_config(checkpoint)
    source = trained.source if trained is not None and cfg.use_run_source else cfg.source
    policy = load_policy(checkpoint, device=str(cfg.eval.get("device", "cpu")))
    spec = policy_spec(policy, float(source.robot_hz), float(source.camera_hz))
    execution = execution_of(cfg, trained, explicit)
    log.info("policy %s: cameras %s at %dx%d, chunk %d, %g Hz robot / %g Hz cameras, %s, torch threads %d",
             checkpoint, list(spec.camera_names), *spec.image_shape, spec.chunk_size, spec.robot_hz,
             spec.camera_hz, execution.as_json(), torch.get_num_threads())
    return PolicyServer(policy, spec, execution, ServeSettings.from_cfg(cfg.serve))
