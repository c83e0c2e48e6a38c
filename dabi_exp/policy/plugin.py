"""The policy seam: which Lightning module a run trains (``model._target_``) and how a trained
one comes back from its checkpoint for evaluation.

A policy is one class and one YAML file, like an augmenter: a :class:`PolicyModule` subclass (a
LightningModule) in your package, and ``conf/model/<name>.yaml`` naming it as ``_target_`` with
its hyperparameters. The class is resolved and type-checked before anything is built; its typed
config is parsed once (:class:`ModelSpec`) and handed down. The checkpoint records the class, so
``load_policy`` rebuilds the same one.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import lightning.pytorch as pl
import numpy as np

DEFAULT_POLICY = "dabi_exp.policy.lightning_module.BiActLightningModule"
POLICY_CLASS_KEY = "policy_class"  # in the checkpoint's hyper_parameters


class PolicyModule(pl.LightningModule):
    """What training and evaluation need from a policy.

    ``__init__(config, camera_names, image_shape, stats=None)`` builds it from its typed config
    (whatever :meth:`parse_config` returns), the cameras in input order, the (H, W) of every frame,
    and the data module's normaliser statistics; it calls ``save_hyperparameters`` with
    :meth:`checkpoint_hparams` so a checkpoint alone rebuilds it. Batches are dicts ``images``
    uint8 [B, n_cams, 3, H, W], ``state`` float32 [B, 15], ``actions`` float32 [B, k, 15],
    ``is_pad`` bool [B, k]. :meth:`predict_actions` is the inference call.
    """

    camera_names: list[str]
    image_shape: tuple[int, int]
    chunk_size: int  # actions per prediction (at camera rate)
    state_dim: int = 15

    @classmethod
    def parse_config(cls, model_cfg: Mapping[str, Any], check_files: bool = True) -> Any:
        """The typed config of ``model`` (without ``_target_``); ValueError naming ``model.<key>``."""
        raise NotImplementedError

    @classmethod
    def from_checkpoint_hparams(cls, hparams: Mapping[str, Any]) -> PolicyModule:
        """An untrained module shaped as the checkpoint describes (its weights are loaded next)."""
        raise NotImplementedError

    @classmethod
    def label_keys(cls, config: Any) -> tuple[str, ...]:
        """Per-episode ``meta.yaml`` labels this policy trains on besides images, state and
        actions (batches then carry ``labels`` float32 [B, L], normalised); none by default."""
        return ()

    @classmethod
    def oracle_keys(cls, config: Any) -> tuple[str, ...]:
        """Per-episode ``meta.yaml`` keys this policy is given as input (batches then carry
        ``oracle`` float32 [B, L], raw; evaluation hands it each trial's true values, and
        ``predict_actions`` takes ``oracle=``); none by default."""
        return ()

    def prepare_training_data(self, datamodule, resume_from=None) -> dict | None:
        """Work on the training data before the first optimizer step, inside the job's cost clock
        (Bi-ACT's frozen encoder pretrains and caches its features here); ``resume_from``: the
        checkpoint a resumed fit continues from, or None. Returns a record training.json keeps
        under ``pretrain``, or None (the default: nothing to do)."""
        return None

    def checkpoint_hparams(self, config: Any) -> dict:
        """Plain containers only (checkpoints load with weights_only unpickling)."""
        return {POLICY_CLASS_KEY: f"{type(self).__module__}.{type(self).__qualname__}"}

    def predict_actions(self, images, state):  # pragma: no cover - interface
        """uint8 [B, n, 3, H, W] and state [B, 15] (robot units) -> actions [B, k, 15] (robot units)."""
        raise NotImplementedError


@dataclass(frozen=True)
class ModelSpec:
    """``model`` parsed once: the policy class and its typed config."""

    cls: type
    config: Any

    @classmethod
    def from_cfg(cls, model_cfg, check_files: bool = True) -> ModelSpec:
        from omegaconf import DictConfig, OmegaConf

        from dabi_exp.util.targets import resolve_target

        if isinstance(model_cfg, ModelSpec):
            return model_cfg
        if isinstance(model_cfg, DictConfig):
            model_cfg = OmegaConf.to_container(model_cfg, resolve=True)
        model_cfg = dict(model_cfg)
        target = model_cfg.pop("_target_", DEFAULT_POLICY)  # configs written before the seam: Bi-ACT
        policy_cls = resolve_target({"_target_": target}, PolicyModule, "model")
        return cls(policy_cls, policy_cls.parse_config(model_cfg, check_files=check_files))

    def build(self, camera_names: Sequence[str], image_shape: Sequence[int],
              stats: Mapping[str, np.ndarray] | None) -> PolicyModule:
        return self.cls(self.config, camera_names, image_shape, stats=stats)


def module_from_checkpoint(ckpt: Mapping[str, Any], where: str) -> PolicyModule:
    """The policy a loaded checkpoint dict describes, with its weights (strict)."""
    from dabi_exp.util.targets import resolve_target

    hp = ckpt["hyper_parameters"]
    target = hp.get(POLICY_CLASS_KEY, DEFAULT_POLICY)  # checkpoints written before the seam: Bi-ACT
    policy_cls = resolve_target({"_target_": target}, PolicyModule, f"{where}: {POLICY_CLASS_KEY}")
    module = policy_cls.from_checkpoint_hparams(hp)
    module.load_state_dict(ckpt["state_dict"], strict=True)
    return module
