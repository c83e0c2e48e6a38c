"""Bi-ACT model configuration (the ``model`` config group), validated up front.

Every field has a documented default; ``BiActConfig.from_cfg`` turns ``cfg.model`` (a DictConfig
or plain mapping) into this dataclass and raises ``ValueError`` naming the offending key
(``model.<key>``) for anything invalid, before any training starts.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import asdict, dataclass, field, fields
from pathlib import Path
from typing import Any

BACKBONES = ("resnet18", "small_cnn")
from dabi_exp.formats.recording import QUANTITIES as STATE_QUANTITIES  # angle, velocity, torque

IMAGE_TOKENS = ("grid", "keypoints")
PRETRAIN = ("none", "spatial_autoencoder")
PRETRAIN_KEYS = ("pretrain", "pretrain_steps", "pretrain_batch", "pretrain_lr", "pretrain_shift")


@dataclass
class BackboneConfig:
    name: str = "resnet18"  # resnet18 | small_cnn
    weights: str | None = None  # local torchvision ResNet-18 state-dict file (resnet18 only)
    lr: float = 1e-5  # learning rate of the backbone's parameter group
    channels: list[int] = field(default_factory=lambda: [32, 64, 96, 128])  # small_cnn stages
    # A frozen self-supervised encoder (policy/spatial_autoencoder.py): `spatial_autoencoder`
    # pretrains the backbone and a spatial softmax of `keypoints` points on the run's own training
    # frames (each camera's frame redrawn, grey at 12x16, from its points), freezes them, caches
    # every frame's points once, and trains the policy on the cached points. `none` (the default)
    # is the backbone trained with the policy, bit for bit. Needs small_cnn, keypoints tokens and
    # no image_shift (the cache holds the recorded frames).
    pretrain: str = "none"
    pretrain_steps: int = 3000   # optimizer steps of the autoencoder
    pretrain_batch: int = 64     # frames per camera per step
    pretrain_lr: float = 1e-3    # Adam
    pretrain_shift: int = 2      # px of random input shift while pretraining (the target unshifted)


@dataclass
class BiActConfig:
    chunk_size: int = 100  # k: actions predicted per step (at camera rate); the batch size is data.batch_size
    # The action grid: the k predicted actions lie `action_stride` camera frames apart (frames
    # s, 2s, ..., ks after the observation), a horizon of k*s frames, and inference interpolates
    # them linearly back to one action per camera frame (ACT predicts 2 s at 50 Hz). 1 (the
    # default) is the original chunk of the next k frames, bit for bit.
    action_stride: int = 1
    lr: float = 1e-5  # transformer / heads learning rate
    weight_decay: float = 1e-4
    kl_weight: float = 10.0  # beta
    hidden_dim: int = 512
    dim_feedforward: int = 3200
    enc_layers: int = 4
    dec_layers: int = 1
    style_enc_layers: int = 4  # CVAE style encoder depth (ACT: same as enc_layers)
    nheads: int = 8
    dropout: float = 0.1
    # std of Gaussian noise added to the normalised follower state while training (0 = off): makes
    # the state an unreliable guide to which demo is being followed, so the cameras must say it
    state_noise: float = 0.0
    latent_dim: int = 32
    # --- seeing options (each off value is the original Bi-ACT) ---
    # How the camera feature map becomes encoder tokens: `grid` (one token per feature-map cell,
    # 2-D sine positions, as ACT) or `keypoints` (a spatial softmax: `keypoints` learned feature
    # points per camera, each token its expected (x, y) plus the features it attends to; the
    # coordinates are sub-cell, so a few-pixel object moving a few pixels moves its token).
    image_tokens: str = "grid"
    keypoints: int = 16
    # Random shift of each training image by up to this many pixels (replicate padding, a random
    # crop back to size; DrQ's augmentation). 0 = off. Keep it below the object's displacement in
    # pixels, or the shift hides the very signal the policy must learn.
    image_shift: int = 0
    # Chance per training sample that the follower-state token is replaced by a learned "no state"
    # token (0 = off); `state_input: false` leaves the state out of the policy's encoder entirely.
    # Both break the copycat shortcut of steering by one's own state instead of the images.
    state_dropout: float = 0.0
    state_input: bool = True
    # Which follower quantities the policy is given (each for all joints): the others are zeroed
    # after normalisation, i.e. held at their training mean, in the state token and the CVAE's
    # style encoder alike. The action target keeps all 15. Used to ask what a channel is worth
    # (e.g. without torque) or to keep what control needs while dropping what names the demo
    # (the arm angles). The default, all three, is the original Bi-ACT.
    state_channels: list[str] = field(default_factory=lambda: list(STATE_QUANTITIES))
    # Weight of each leader quantity's L1 in the action loss (the loss is divided by the weights'
    # sum over the action's elements, so equal weights are the plain mean). An L1 gradient is as
    # large for a torque element as for an angle one, so with equal weights 10 of the 15 elements
    # pulling the network are the hard-to-predict velocity and torque; the grasp needs the angles.
    # All 1.0 (the default) is the original loss, bit for bit; train/l1 is always the plain mean.
    action_weights: dict[str, float] = field(default_factory=lambda: {q: 1.0 for q in STATE_QUANTITIES})
    # Torque that grips: each leader-torque element's L1 weight is scaled by 1 + c*min(|z|, 3),
    # z its normalised target, so the large torques of grip and contact pull the network harder
    # than the near-mean torques of free motion (the grip rides on the predicted torque through
    # the four-channel controller). 0 (the default) is the loss without it, bit for bit.
    torque_contact_weight: float = 0.0
    # The CVAE style encoder and its KL term; false trains a plain deterministic transformer (z = 0).
    use_cvae: bool = True
    # Training-only auxiliary head predicting these per-episode labels (meta.yaml keys holding a
    # number or a list of numbers, e.g. object_xy) from the visual features; its loss, normalised
    # per label, is weighted by aux_weight. Off when aux_weight is 0; data without the labels is
    # refused. Never used at inference.
    aux_targets: list[str] = field(default_factory=list)
    aux_weight: float = 0.0
    # Oracle state (a sim-only diagnostic, never a study default): these per-episode meta.yaml
    # keys (numbers or lists of numbers, e.g. object_xy, cabinet_xy) are given to the policy as one
    # more encoder token, in training from each demo's meta.yaml and in evaluation from the trial's
    # true scene. It measures the ceiling of perfect perception of the placement. [] = off (the
    # model, its parameters and its checkpoints are those without the option, bit for bit).
    oracle_inputs: list[str] = field(default_factory=list)
    state_dim: int = 15
    action_dim: int = 15
    backbone: BackboneConfig = field(default_factory=BackboneConfig)

    def to_dict(self) -> dict[str, Any]:
        out = asdict(self)
        if not out["oracle_inputs"]:  # off: the checkpoint's hyper-parameters as before the option
            out.pop("oracle_inputs")
        if not out["torque_contact_weight"]:  # likewise
            out.pop("torque_contact_weight")
        if out["backbone"]["pretrain"] == "none":  # likewise
            for key in PRETRAIN_KEYS:
                out["backbone"].pop(key)
        return out

    @property
    def equal_action_weights(self) -> bool:
        return len(set(self.action_weights.values())) == 1

    @classmethod
    def from_cfg(cls, cfg: Mapping[str, Any] | Any, check_weights_file: bool = True,
                 from_checkpoint: bool = False) -> BiActConfig:
        """Parse and validate ``model``; an instance passes through (already validated once).
        ``from_checkpoint`` accepts the ``batch_size`` key checkpoints written before
        ``data.batch_size`` owned it stored (it never shaped the model)."""
        if isinstance(cfg, BiActConfig):
            return cfg
        try:  # DictConfig -> plain containers, resolving interpolations
            from omegaconf import DictConfig, OmegaConf

            if isinstance(cfg, DictConfig):
                cfg = OmegaConf.to_container(cfg, resolve=True)
        except ImportError:  # pragma: no cover
            pass
        cfg = dict(cfg)
        if "batch_size" in cfg:
            if not from_checkpoint:
                raise ValueError("model.batch_size: the batch size is a data setting now; set "
                                 f"data.batch_size={cfg['batch_size']} instead")
            cfg.pop("batch_size")
        allowed = {f.name for f in fields(cls)} | {"name"}
        unknown = sorted(k for k in cfg if k not in allowed and not str(k).startswith("_"))
        if unknown:
            raise ValueError(f"unknown model config key(s): {', '.join('model.' + k for k in unknown)}")
        bb = dict(cfg.pop("backbone", None) or {})
        bb_allowed = {f.name for f in fields(BackboneConfig)}
        bb_unknown = sorted(k for k in bb if k not in bb_allowed)
        if bb_unknown:
            raise ValueError(
                f"unknown model config key(s): {', '.join('model.backbone.' + k for k in bb_unknown)}"
            )
        cfg.pop("name", None)
        cfg = {k: v for k, v in cfg.items() if not str(k).startswith("_")}
        out = cls(**cfg, backbone=BackboneConfig(**bb))
        out.validate(check_weights_file=check_weights_file)
        return out

    def validate(self, check_weights_file: bool = True) -> None:
        def need(cond: bool, key: str, what: str) -> None:
            if not cond:
                raise ValueError(f"model.{key} {what}, got {getattr_path(self, key)!r}")

        for key in ("chunk_size", "action_stride", "hidden_dim", "dim_feedforward", "enc_layers", "dec_layers",
                    "style_enc_layers", "nheads", "latent_dim", "state_dim", "action_dim"):
            value = getattr(self, key)
            need(isinstance(value, int) and not isinstance(value, bool) and value >= 1, key,
                 "must be an integer >= 1")
        need(self.hidden_dim % 2 == 0, "hidden_dim", "must be even (2-D sine position embedding)")
        need(self.hidden_dim % self.nheads == 0, "hidden_dim", f"must be divisible by model.nheads={self.nheads}")
        need(_is_num(self.lr) and self.lr > 0, "lr", "must be > 0")
        need(_is_num(self.weight_decay) and self.weight_decay >= 0, "weight_decay", "must be >= 0")
        need(_is_num(self.kl_weight) and self.kl_weight >= 0, "kl_weight", "must be >= 0")
        need(_is_num(self.dropout) and 0 <= self.dropout < 1, "dropout", "must be in [0, 1)")
        need(_is_num(self.state_noise) and self.state_noise >= 0, "state_noise", "must be >= 0")
        need(self.image_tokens in IMAGE_TOKENS, "image_tokens", f"must be one of {list(IMAGE_TOKENS)}")
        need(isinstance(self.keypoints, int) and not isinstance(self.keypoints, bool) and self.keypoints >= 1,
             "keypoints", "must be an integer >= 1")
        need(isinstance(self.image_shift, int) and not isinstance(self.image_shift, bool) and self.image_shift >= 0,
             "image_shift", "must be an integer >= 0 (pixels)")
        need(_is_num(self.state_dropout) and 0 <= self.state_dropout <= 1, "state_dropout", "must be in [0, 1]")
        need(isinstance(self.state_input, bool), "state_input", "must be true or false")
        need(isinstance(self.state_channels, (list, tuple)) and len(self.state_channels) >= 1
             and all(c in STATE_QUANTITIES for c in self.state_channels)
             and len(set(self.state_channels)) == len(self.state_channels),
             "state_channels", f"must be a non-empty list of distinct names from {list(STATE_QUANTITIES)}")
        self.state_channels = list(self.state_channels)
        need(self.state_dim % len(STATE_QUANTITIES) == 0 or self.state_channels == list(STATE_QUANTITIES),
             "state_channels", f"needs model.state_dim={self.state_dim} to be {len(STATE_QUANTITIES)} "
             "blocks (angle, velocity, torque per joint) to pick channels")
        need(isinstance(self.action_weights, Mapping) and set(self.action_weights) == set(STATE_QUANTITIES)
             and all(_is_num(w) and w >= 0 for w in self.action_weights.values())
             and any(w > 0 for w in self.action_weights.values()),
             "action_weights", f"must map each of {list(STATE_QUANTITIES)} to a weight >= 0 (not all 0)")
        self.action_weights = {q: float(self.action_weights[q]) for q in STATE_QUANTITIES}
        need(self.action_dim % len(STATE_QUANTITIES) == 0 or self.equal_action_weights,
             "action_weights", f"needs model.action_dim={self.action_dim} to be {len(STATE_QUANTITIES)} "
             "blocks (angle, velocity, torque per joint) to weight quantities")
        need(_is_num(self.torque_contact_weight) and self.torque_contact_weight >= 0, "torque_contact_weight",
             "must be >= 0")
        need(self.action_dim % len(STATE_QUANTITIES) == 0 or not self.torque_contact_weight,
             "torque_contact_weight", f"needs model.action_dim={self.action_dim} to be {len(STATE_QUANTITIES)} "
             "blocks (angle, velocity, torque per joint) to find the torques")
        need(isinstance(self.use_cvae, bool), "use_cvae", "must be true or false")
        need(_is_num(self.aux_weight) and self.aux_weight >= 0, "aux_weight", "must be >= 0")
        need(isinstance(self.aux_targets, (list, tuple)) and all(isinstance(k, str) and k for k in self.aux_targets),
             "aux_targets", "must be a list of meta.yaml keys")
        self.aux_targets = list(self.aux_targets)
        need(not (self.aux_weight > 0 and not self.aux_targets), "aux_targets",
             "must name at least one meta.yaml label when model.aux_weight > 0")
        need(isinstance(self.oracle_inputs, (list, tuple))
             and all(isinstance(k, str) and k for k in self.oracle_inputs)
             and len(set(self.oracle_inputs)) == len(self.oracle_inputs),
             "oracle_inputs", "must be a list of distinct meta.yaml keys (e.g. [object_xy, cabinet_xy]), or []")
        self.oracle_inputs = list(self.oracle_inputs)
        need(self.backbone.name in BACKBONES, "backbone.name", f"must be one of {list(BACKBONES)}")
        need(_is_num(self.backbone.lr) and self.backbone.lr >= 0, "backbone.lr", "must be >= 0")
        if self.backbone.name == "small_cnn":
            ch = self.backbone.channels
            need(isinstance(ch, (list, tuple)) and len(ch) >= 1 and all(isinstance(c, int) and c >= 1 for c in ch),
                 "backbone.channels", "must be a non-empty list of positive integers")
            need(self.backbone.weights in (None, ""), "backbone.weights",
                 "is only supported for backbone.name=resnet18")
        bb = self.backbone
        need(bb.pretrain in PRETRAIN, "backbone.pretrain", f"must be one of {list(PRETRAIN)}")
        for key in ("pretrain_steps", "pretrain_batch"):
            value = getattr(bb, key)
            need(isinstance(value, int) and not isinstance(value, bool) and value >= 1, f"backbone.{key}",
                 "must be an integer >= 1")
        need(_is_num(bb.pretrain_lr) and bb.pretrain_lr > 0, "backbone.pretrain_lr", "must be > 0")
        need(isinstance(bb.pretrain_shift, int) and not isinstance(bb.pretrain_shift, bool) and bb.pretrain_shift >= 0,
             "backbone.pretrain_shift", "must be an integer >= 0 (pixels)")
        if bb.pretrain != "none":
            need(bb.name == "small_cnn", "backbone.pretrain", "needs model.backbone.name=small_cnn")
            need(self.image_tokens == "keypoints", "backbone.pretrain",
                 "needs model.image_tokens=keypoints (the encoder's feature points are the image tokens)")
            need(self.image_shift == 0, "backbone.pretrain",
                 f"needs model.image_shift=0 (the cache holds the recorded frames; got image_shift={self.image_shift})")
        if self.backbone.weights in ("",):
            self.backbone.weights = None
        if self.backbone.weights is not None:
            need(isinstance(self.backbone.weights, (str, Path)), "backbone.weights", "must be a local file path")
            if "://" in str(self.backbone.weights):
                raise ValueError(
                    f"model.backbone.weights must be a local file path (nothing is downloaded), "
                    f"got {self.backbone.weights!r}"
                )
            if check_weights_file and not Path(self.backbone.weights).expanduser().is_file():
                raise ValueError(f"model.backbone.weights: no such file: {self.backbone.weights}")


def _is_num(v: Any) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def getattr_path(obj: Any, dotted: str) -> Any:
    for part in dotted.split("."):
        obj = getattr(obj, part)
    return obj
