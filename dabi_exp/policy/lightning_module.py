"""Lightning wrapper: normaliser + Bi-ACT network, loss, optimiser, logging.

The checkpoint is self-contained: hyperparameters (model config, camera names, image shape) via
``save_hyperparameters`` and the normaliser's mean/std as buffers in the state dict. Mixed
precision (``trainer.precision=bf16-mixed``) and gradient clipping are the Trainer's job.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
import torch

from .bi_act import BiActModel, kl_divergence, masked_l1
from .config import BiActConfig
from .normalizer import Normalizer
from .plugin import PolicyModule
from .schedule import attach_schedule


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
    ) -> None:
        super().__init__()
        cfg = BiActConfig.from_cfg(model_cfg, check_weights_file=load_backbone_weights)  # typed: as is
        # Plain containers only, so the checkpoint loads with weights_only-style unpickling.
        self.save_hyperparameters(
            {"model_cfg": cfg.to_dict(), "camera_names": list(camera_names),
             "image_shape": [int(s) for s in image_shape], **self.checkpoint_hparams(cfg)}
        )
        self.cfg = cfg
        self.camera_names = list(camera_names)
        self.image_shape = tuple(int(s) for s in image_shape)
        self.chunk_size, self.state_dim, self.action_dim = cfg.chunk_size, cfg.state_dim, cfg.action_dim
        self.normalizer = Normalizer(cfg.state_dim, cfg.action_dim)
        if stats is not None:
            self.normalizer.set_stats(stats)
        self.model = BiActModel(cfg, load_backbone_weights=load_backbone_weights)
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
        return cls(cfg, hparams["camera_names"], hparams["image_shape"], stats=None, load_backbone_weights=False)

    # -- loss -------------------------------------------------------------------------------
    def compute_loss(self, batch: Mapping[str, torch.Tensor]) -> dict[str, torch.Tensor]:
        state = self.normalizer.normalize_state(batch["state"].float())
        if self.training and self.cfg.state_noise > 0:  # no draw when off: defaults stay bit-identical
            state = state + self.cfg.state_noise * torch.randn_like(state)
        actions = self.normalizer.normalize_action(batch["actions"].float())
        is_pad = batch["is_pad"].bool()
        pred, mu, logvar = self.model(batch["images"], state, actions, is_pad)
        l1 = masked_l1(pred.float(), actions, is_pad)
        kl = kl_divergence(mu.float(), logvar.float())
        return {"loss": l1 + self.cfg.kl_weight * kl, "l1": l1, "kl": kl}

    def training_step(self, batch, batch_idx):
        out = self.compute_loss(batch)
        bs = batch["state"].shape[0]
        self.log("train/loss", out["loss"], prog_bar=True, batch_size=bs)
        self.log("train/l1", out["l1"], batch_size=bs)
        self.log("train/kl", out["kl"], batch_size=bs)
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
    def predict_actions(self, images: torch.Tensor, state: torch.Tensor) -> torch.Tensor:
        """uint8 [B, n, 3, H, W], state [B, 15] in robot units -> actions [B, k, 15], robot units, z = 0."""
        pred, _, _ = self.model(images, self.normalizer.normalize_state(state.float()))
        return self.normalizer.unnormalize_action(pred.float())
