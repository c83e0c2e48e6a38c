"""Lightning wrapper: normaliser + Bi-ACT network, loss, optimiser, logging.

The checkpoint is self-contained: hyperparameters (model config, camera names, image shape) via
``save_hyperparameters`` and the normaliser's mean/std as buffers in the state dict. Mixed
precision (``trainer.precision=bf16-mixed``) and gradient clipping are the Trainer's job.
"""

from __future__ import annotations

import logging
import time
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import torch

from .bi_act import (BiActModel, contact_weights, elementwise_masked_l1, kl_divergence, masked_l1,
                     weighted_masked_l1)
from .config import STATE_QUANTITIES, BiActConfig
from .normalizer import Normalizer
from .plugin import PolicyModule
from .schedule import attach_schedule
from .spatial_autoencoder import frame_keypoints, pretrain_spatial_autoencoder
from .training_inputs import perturb_training_inputs

log = logging.getLogger(__name__)


def per_action_element(cfg: BiActConfig, per_quantity: Mapping[str, float]) -> torch.Tensor:
    """A value per leader quantity -> one per action element [action_dim] (joints within a block)."""
    per = cfg.action_dim // len(STATE_QUANTITIES)
    return torch.tensor([float(per_quantity[q]) for q in STATE_QUANTITIES]).repeat_interleave(per)


class BiActLightningModule(PolicyModule):
    """Bi-ACT (``model._target_: dabi_exp.policy.BiActLightningModule``): ACT's CVAE transformer on
    bilateral-control states."""

    def __init__(
        self,
        model_cfg: BiActConfig | Mapping[str, Any],
        camera_names: Sequence[str],
        image_shape: Sequence[int],
        stats: Mapping[str, np.ndarray] | None = None,
        load_backbone_weights: bool = True,
        aux_dim: int | None = None,
        oracle_dim: int | None = None,
    ) -> None:
        """``aux_dim``: outputs of the auxiliary head (from a checkpoint); None = the width of
        ``stats["label_mean"]`` when ``model.aux_weight`` > 0, else 0. ``oracle_dim``: width of
        the oracle vector (from a checkpoint); None = that of ``stats["oracle_mean"]`` when
        ``model.oracle_inputs`` is set, else 0."""
        super().__init__()
        cfg = BiActConfig.from_cfg(model_cfg, check_weights_file=load_backbone_weights)  # typed: as is
        if aux_dim is None:
            aux_dim = 0
            if cfg.aux_weight > 0:
                if stats is None or "label_mean" not in stats:
                    raise ValueError("model.aux_weight > 0 needs labelled data (model.aux_targets in every "
                                     "episode's meta.yaml); the data module gave no label statistics")
                aux_dim = int(np.asarray(stats["label_mean"]).size)
        if oracle_dim is None:
            oracle_dim = 0
            if cfg.oracle_inputs:
                if stats is None or "oracle_mean" not in stats:
                    raise ValueError(f"model.oracle_inputs={cfg.oracle_inputs} needs those keys in every "
                                     "episode's meta.yaml; the data module gave no oracle statistics")
                oracle_dim = int(np.asarray(stats["oracle_mean"]).size)
        if bool(oracle_dim) != bool(cfg.oracle_inputs):
            raise ValueError(f"model.oracle_inputs={cfg.oracle_inputs} does not fit an oracle width of {oracle_dim}")
        # Plain containers only, so the checkpoint loads with weights_only-style unpickling.
        hparams = {"model_cfg": cfg.to_dict(), "camera_names": list(camera_names),
                   "image_shape": [int(s) for s in image_shape], **self.checkpoint_hparams(cfg)}
        if aux_dim:
            hparams["aux_dim"] = int(aux_dim)  # only when used: checkpoints of the defaults unchanged
        if oracle_dim:
            hparams["oracle_dim"] = int(oracle_dim)  # likewise
        self.save_hyperparameters(hparams)
        self.cfg = cfg
        self.camera_names = list(camera_names)
        self.image_shape = tuple(int(s) for s in image_shape)
        # actions per prediction at camera rate (the protocol's chunk): k, or k*s on a coarser grid
        self.chunk_size = cfg.chunk_size * cfg.action_stride
        self.state_dim, self.action_dim = cfg.state_dim, cfg.action_dim
        # model.oracle_inputs: the meta.yaml keys the policy is given, and their width
        self.oracle_inputs, self.oracle_dim = list(cfg.oracle_inputs), int(oracle_dim)
        self.normalizer = Normalizer(cfg.state_dim, cfg.action_dim, oracle_dim=int(oracle_dim))
        if stats is not None:
            self.normalizer.set_stats(stats)
        self.model = BiActModel(cfg, load_backbone_weights=load_backbone_weights,
                                n_cameras=len(self.camera_names), aux_dim=int(aux_dim), oracle_dim=int(oracle_dim))
        if not cfg.equal_action_weights or cfg.torque_contact_weight:
            # model.action_weights over the quantity blocks, made once (the contact weight's base too)
            self.register_buffer("action_weight", per_action_element(cfg, cfg.action_weights),
                                 persistent=False)
        if cfg.torque_contact_weight:  # which action elements are leader torques
            self.register_buffer("torque_mask", per_action_element(cfg, {q: float(q == "torque") for q in
                                                                        STATE_QUANTITIES}), persistent=False)
        self.optimizer_options: dict[str, Any] = {}  # e.g. {"fused": True} (trainer.fused_optimizer)
        # (Schedule, total optimizer steps) set by train_policy; None = constant learning rates
        self.lr_schedule = None

    @classmethod
    def parse_config(cls, model_cfg, check_files: bool = True) -> BiActConfig:
        return BiActConfig.from_cfg(model_cfg, check_weights_file=check_files)

    @classmethod
    def from_checkpoint_hparams(cls, hparams) -> BiActLightningModule:
        # pretrained backbone files are not needed: their weights are in the state dict
        cfg = BiActConfig.from_cfg(hparams["model_cfg"], check_weights_file=False, from_checkpoint=True)
        return cls(cfg, hparams["camera_names"], hparams["image_shape"], stats=None, load_backbone_weights=False,
                   aux_dim=int(hparams.get("aux_dim", 0)), oracle_dim=int(hparams.get("oracle_dim", 0)))

    @classmethod
    def label_keys(cls, config: BiActConfig) -> tuple[str, ...]:
        return tuple(config.aux_targets) if config.aux_weight > 0 else ()

    @classmethod
    def oracle_keys(cls, config: BiActConfig) -> tuple[str, ...]:
        return tuple(config.oracle_inputs)

    def _oracle(self, oracle) -> torch.Tensor | None:
        """The raw oracle vector [B, L] (robot-world units, as meta.yaml holds it) normalised;
        None for a model without oracle inputs (a given one is refused by the model)."""
        if oracle is None:
            if self.oracle_dim:
                raise ValueError(f"model.oracle_inputs={self.oracle_inputs}: the batch has no 'oracle' "
                                 "(the data module must be built with the policy's oracle_keys)")
            return None
        oracle = torch.as_tensor(oracle).float()
        return self.normalizer.normalize_oracle(oracle) if self.oracle_dim else oracle

    # -- before the first step ---------------------------------------------------------------
    def prepare_training_data(self, datamodule, resume_from: Path | None = None) -> dict | None:
        """``model.backbone.pretrain``: pretrain the encoder on the training episodes' frames (or,
        resuming, take its frozen weights from ``resume_from``), freeze it, and hand the data
        module's datasets every frame's cached points. Returns training.json's ``pretrain`` record
        (None with the option off: nothing is done, nothing drawn)."""
        if not self.model.pretrained_points:
            return None
        bb = self.cfg.backbone
        train_set = datamodule.train_dataset
        if resume_from is not None:  # the frozen encoder is the checkpoint's: no second pretraining
            state = torch.load(resume_from, map_location="cpu", weights_only=True)["state_dict"]
            encoder = {k: v for k, v in state.items() if k.startswith(("model.backbone.", "model.sae_keypoints."))}
            self.load_state_dict(encoder, strict=False)
            for p in (*self.model.backbone.parameters(), *self.model.sae_keypoints.parameters()):
                p.requires_grad_(False)
            record = {"method": bb.pretrain, "resumed_from": str(resume_from)}
        else:
            frames = {name: [ep.cameras[name].frames for ep in train_set.episodes] for name in train_set.camera_names}
            record = pretrain_spatial_autoencoder(self.model, frames, bb.pretrain_steps, bb.pretrain_batch,
                                                  bb.pretrain_lr, bb.pretrain_shift)
        cpu0 = time.process_time()
        self.model.eval()
        for dataset in (train_set, datamodule.val_dataset):
            if dataset is not None:
                dataset.use_frame_points([{name: frame_keypoints(self.model, ep.cameras[name].frames)
                                           for name in dataset.camera_names} for ep in dataset.episodes])
        self.model.train()
        record["cache_frames"] = int(sum(len(ep.cameras[n].frames) for ep in train_set.episodes
                                         for n in train_set.camera_names))
        record["cache_cpu_seconds"] = round(time.process_time() - cpu0, 3)
        log.info("Frozen encoder: %d training frames' points cached in %.1f CPU s", record["cache_frames"],
                 record["cache_cpu_seconds"])
        return record

    # -- loss -------------------------------------------------------------------------------
    def compute_loss(self, batch: Mapping[str, torch.Tensor]) -> dict[str, torch.Tensor]:
        state = self.normalizer.normalize_state(batch["state"].float())
        actions = self.normalizer.normalize_action(batch["actions"].float())
        is_pad = batch["is_pad"].bool()
        images = batch.get("images")  # None where the dataset serves a frozen encoder's cached points
        if self.training:  # training_inputs.py: no draw when off, so defaults stay bit-identical
            images, state = perturb_training_inputs(images, state, self.cfg.state_noise, self.cfg.image_shift)
        aux = self.model.aux_head is not None and "labels" in batch
        out = self.model(images, state, actions, is_pad, return_aux=aux, oracle=self._oracle(batch.get("oracle")),
                         image_points=batch.get("image_points"))
        pred, mu, logvar = out[:3]
        l1 = masked_l1(pred.float(), actions, is_pad)
        kl = kl_divergence(mu.float(), logvar.float()) if mu is not None else torch.zeros((), device=l1.device)
        if self.cfg.torque_contact_weight:
            weights = contact_weights(actions, self.action_weight, self.torque_mask,
                                      float(self.cfg.torque_contact_weight))
            loss = elementwise_masked_l1(pred.float(), actions, is_pad, weights) + self.cfg.kl_weight * kl
        elif self.cfg.equal_action_weights:  # the original loss: no weighting op, bit for bit
            loss = l1 + self.cfg.kl_weight * kl
        else:
            loss = weighted_masked_l1(pred.float(), actions, is_pad, self.action_weight)
            loss = loss + self.cfg.kl_weight * kl
        losses = {"l1": l1, "kl": kl}
        if aux:
            losses["aux"] = torch.nn.functional.mse_loss(out[3].float(), batch["labels"].float())
            loss = loss + self.cfg.aux_weight * losses["aux"]
        return {"loss": loss, **losses}

    def training_step(self, batch, batch_idx):
        out = self.compute_loss(batch)
        bs = batch["state"].shape[0]
        self.log("train/loss", out["loss"], prog_bar=True, batch_size=bs)
        self.log("train/l1", out["l1"], batch_size=bs)
        self.log("train/kl", out["kl"], batch_size=bs)
        if "aux" in out:
            self.log("train/aux", out["aux"], batch_size=bs)
        return out["loss"]

    def validation_step(self, batch, batch_idx):
        out = self.compute_loss(batch)
        bs = batch["state"].shape[0]
        self.log("val/loss", out["loss"], prog_bar=True, batch_size=bs, sync_dist=True)
        self.log("val/l1", out["l1"], batch_size=bs, sync_dist=True)
        self.log("val/kl", out["kl"], batch_size=bs, sync_dist=True)
        return out["loss"]

    # -- optimiser --------------------------------------------------------------------------
    def configure_optimizers(self):
        backbone_ids = {id(p) for p in self.model.backbone_parameters()}
        params = [p for p in self.parameters() if p.requires_grad]
        groups = [
            {"params": [p for p in params if id(p) not in backbone_ids], "lr": self.cfg.lr},
            {"params": [p for p in params if id(p) in backbone_ids], "lr": self.cfg.backbone.lr},
        ]
        groups = [g for g in groups if g["params"]]
        optimizer = torch.optim.AdamW(groups, lr=self.cfg.lr, weight_decay=self.cfg.weight_decay,
                                      **self.optimizer_options)
        return attach_schedule(optimizer, *self.lr_schedule) if self.lr_schedule else optimizer

    # -- inference helper -------------------------------------------------------------------
    @torch.no_grad()
    def predict_actions(self, images: torch.Tensor, state: torch.Tensor,
                        oracle: torch.Tensor | None = None) -> torch.Tensor:
        """uint8 [B, n, 3, H, W], state [B, 15] in robot units -> actions [B, k*s, 15] (one per
        camera frame; s = ``model.action_stride``), robot units, z = 0. ``oracle`` [B, L]: the raw
        values of ``model.oracle_inputs`` (needed by, and only by, such a model)."""
        pred, _, _ = self.model(images, self.normalizer.normalize_state(state.float()), oracle=self._oracle(oracle))
        actions = self.normalizer.unnormalize_action(pred.float())
        if self.cfg.action_stride > 1:
            actions = per_frame_actions(actions, self.cfg.action_stride)
        return actions


def per_frame_actions(anchors: torch.Tensor, stride: int) -> torch.Tensor:
    """[B, k, D] actions at frames s, 2s, .., ks after the observation -> [B, k*s, D] at frames
    1 .. ks: linear between neighbouring anchors, extrapolated from the first two before frame s
    (a single anchor is held)."""
    k = anchors.shape[1]
    if k == 1:
        return anchors.expand(-1, stride, -1).clone()
    frames = torch.arange(1, k * stride + 1, dtype=anchors.dtype, device=anchors.device)
    pos = frames / stride - 1.0  # in anchor units: anchor j sits at j
    lo = pos.floor().clamp(0, k - 2).long()
    frac = (pos - lo.to(pos.dtype)).view(1, -1, 1)
    a, b = anchors[:, lo], anchors[:, lo + 1]
    return a + frac * (b - a)
