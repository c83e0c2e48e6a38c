"""Bi-ACT network: ACT's CVAE transformer over two cameras and the 15-dim follower state.

Shapes (B batch, n cameras, k chunk, d hidden):
- style encoder (training only): [CLS, state, a_1..a_k] (+ fixed 1-D sine positions, padded actions
  masked out) -> CLS output -> (mu, logvar) of the 32-d latent z; reparameterised when training,
  z = mu in eval with actions given, z = 0 when no actions are given (inference);
- encoder: [z token, state token, n*h*w image tokens] with learned embeddings for the first two
  and a 2-D sine embedding for the image tokens (same for every camera, as in ACT); with
  ``model.oracle_inputs`` one more token after the state's, the projected oracle vector with its
  own learned position;
- decoder: k learned queries cross-attending the encoder memory -> k x 15 leader actions.
State and actions come in normalised; images come in as uint8 and are normalised here.
"""

from __future__ import annotations

import torch
from torch import nn

from .config import STATE_QUANTITIES, BiActConfig
from .position_encoding import sine_position_embedding_2d, sine_position_table_1d
from .resnet import ResNet18
from .small_cnn import SmallCNN
from .transformer import Decoder, Encoder

IMAGENET_MEAN = (0.485, 0.456, 0.406)
IMAGENET_STD = (0.229, 0.224, 0.225)


def build_backbone(cfg: BiActConfig, load_weights: bool = True) -> nn.Module:
    if cfg.backbone.name == "resnet18":
        net = ResNet18()
        if load_weights and cfg.backbone.weights:
            net.load_torchvision_weights(cfg.backbone.weights)
        return net
    if cfg.backbone.name == "small_cnn":
        return SmallCNN(tuple(cfg.backbone.channels))
    raise ValueError(f"model.backbone.name: unknown backbone {cfg.backbone.name!r}")


class SpatialSoftmax(nn.Module):
    """Feature map -> ``n`` keypoints: a 1x1 conv scores every cell per keypoint, a softmax over
    the cells (learned temperature) turns the scores into an attention map, and each keypoint is the
    map's expected (x, y) in [-1, 1] plus the features it attends to (Levine et al. 2016's feature
    points, the pooling robomimic and Diffusion Policy use)."""

    def __init__(self, channels: int, n: int) -> None:
        super().__init__()
        self.score = nn.Conv2d(channels, n, kernel_size=1)
        self.log_temperature = nn.Parameter(torch.zeros(()))

    def forward(self, feat: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """[B, C, h, w] -> (xy [B, n, 2], attended features [B, n, C])."""
        h, w = feat.shape[-2:]
        attn = (self.score(feat).flatten(2) / self.log_temperature.exp()).softmax(-1)  # [B, n, h*w]
        ys = torch.linspace(-1.0, 1.0, h, device=feat.device, dtype=attn.dtype)
        xs = torch.linspace(-1.0, 1.0, w, device=feat.device, dtype=attn.dtype)
        grid_y, grid_x = torch.meshgrid(ys, xs, indexing="ij")
        coords = torch.stack([grid_x.reshape(-1), grid_y.reshape(-1)], dim=-1)  # [h*w, 2]
        xy = attn @ coords
        pooled = attn @ feat.flatten(2).transpose(1, 2).to(attn.dtype)  # [B, n, C]
        return xy, pooled


class BiActModel(nn.Module):
    def __init__(self, cfg: BiActConfig, load_backbone_weights: bool = True, n_cameras: int = 2,
                 aux_dim: int = 0, oracle_dim: int = 0) -> None:
        """``n_cameras``: inputs per sample (keypoint embeddings are per camera); ``aux_dim``: outputs
        of the training-only auxiliary head (0 = none); ``oracle_dim``: width of the oracle vector
        (``model.oracle_inputs``; 0 = no oracle token)."""
        super().__init__()
        self.cfg = cfg
        d, k = cfg.hidden_dim, cfg.chunk_size
        self.backbone = build_backbone(cfg, load_weights=load_backbone_weights)
        self.input_proj = nn.Conv2d(self.backbone.out_channels, d, kernel_size=1)
        if cfg.image_tokens == "keypoints":
            self.keypoints = SpatialSoftmax(d, cfg.keypoints)
            self.keypoint_xy_proj = nn.Linear(2, d)
            # which camera and which feature point a token is: a learned position per token
            self.keypoint_pos = nn.Embedding(n_cameras * cfg.keypoints, d)
        if not cfg.state_input or cfg.state_dropout > 0:
            self.no_state = nn.Parameter(torch.zeros(d))  # the state token when dropped
        if list(cfg.state_channels) != list(STATE_QUANTITIES):
            per = cfg.state_dim // len(STATE_QUANTITIES)  # joints per quantity block
            keep = torch.tensor([q in cfg.state_channels for q in STATE_QUANTITIES]).repeat_interleave(per)
            self.register_buffer("state_mask", keep.float(), persistent=False)
        else:
            self.state_mask = None  # all channels given: no multiply, the original network bit for bit
        self.aux_head = nn.Sequential(nn.Linear(d, d), nn.ReLU(), nn.Linear(d, aux_dim)) if aux_dim else None
        self.register_buffer("image_mean", torch.tensor(IMAGENET_MEAN).view(1, 3, 1, 1), persistent=False)
        self.register_buffer("image_std", torch.tensor(IMAGENET_STD).view(1, 3, 1, 1), persistent=False)

        # CVAE style encoder
        self.cls_embed = nn.Embedding(1, d)
        self.encoder_state_proj = nn.Linear(cfg.state_dim, d)
        self.encoder_action_proj = nn.Linear(cfg.action_dim, d)
        self.style_encoder = Encoder(cfg.style_enc_layers, d, cfg.nheads, cfg.dim_feedforward, cfg.dropout)
        self.latent_proj = nn.Linear(d, 2 * cfg.latent_dim)
        self.register_buffer("style_pos", sine_position_table_1d(k + 2, d).unsqueeze(0), persistent=False)

        # policy transformer
        self.latent_out_proj = nn.Linear(cfg.latent_dim, d)
        self.state_proj = nn.Linear(cfg.state_dim, d)
        self.extra_pos_embed = nn.Embedding(2, d)  # for the latent and state tokens
        self.encoder = Encoder(cfg.enc_layers, d, cfg.nheads, cfg.dim_feedforward, cfg.dropout)
        self.decoder = Decoder(cfg.dec_layers, d, cfg.nheads, cfg.dim_feedforward, cfg.dropout)
        self.query_embed = nn.Embedding(k, d)
        self.action_head = nn.Linear(d, cfg.action_dim)
        # model.oracle_inputs: built last, so every other parameter draws the init it draws without
        # the option; its own position (extra_pos_embed keeps its two rows)
        self.oracle_dim = int(oracle_dim)
        if self.oracle_dim:
            self.oracle_proj = nn.Linear(self.oracle_dim, d)
            self.oracle_pos = nn.Embedding(1, d)
        # model.backbone.pretrain=spatial_autoencoder: the frozen encoder's own feature points
        # (spatial_autoencoder.py), read straight off the backbone; built last, like the oracle's
        self.pretrained_points = cfg.backbone.pretrain == "spatial_autoencoder"
        if self.pretrained_points:
            self.sae_keypoints = SpatialSoftmax(self.backbone.out_channels, cfg.keypoints)
        self._pos_cache: dict[tuple, torch.Tensor] = {}
        self.channels_last = False  # backbone input in NHWC (trainer.channels_last)

    def backbone_parameters(self):
        return self.backbone.parameters()

    def _image_pos(self, h: int, w: int, ref: torch.Tensor) -> torch.Tensor:
        key = (h, w, ref.device, ref.dtype)
        pos = self._pos_cache.get(key)
        if pos is None:
            pos = sine_position_embedding_2d(h, w, self.cfg.hidden_dim, device=ref.device, dtype=ref.dtype)
            pos = pos.flatten(2).transpose(1, 2)  # [1, h*w, d]
            self._pos_cache[key] = pos
        return pos

    def encode_images(self, images: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """uint8 [B, n, 3, H, W] -> tokens [B, n*t, d] and their positions [1, n*t, d] (t = h*w
        grid cells, or the keypoints per camera)."""
        tokens, pos, _ = self._encode_images(images)
        return tokens, pos

    def _normalised(self, images: torch.Tensor) -> torch.Tensor:
        """uint8 [N, 3, H, W] -> the backbone's float input."""
        x = images.float().div_(255.0)
        x = (x - self.image_mean) / self.image_std
        return x.contiguous(memory_format=torch.channels_last) if self.channels_last else x

    def keypoints_of(self, images: torch.Tensor) -> torch.Tensor:
        """uint8 [N, 3, H, W] -> the pretrained encoder's feature points (x, y) [N, K, 2]
        (``model.backbone.pretrain``; what the feature cache holds per frame)."""
        xy, _ = self.sae_keypoints(self.backbone(self._normalised(images)))
        return xy

    def point_tokens(self, xy: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        """The pretrained encoder's points [B, n, K, 2] -> (tokens [B, n*K, d], positions, xy [B, n*K, 2])."""
        b, n, k = xy.shape[:3]
        flat = xy.reshape(b, n * k, 2).to(self.keypoint_xy_proj.weight.dtype)
        return self.keypoint_xy_proj(flat), self.keypoint_pos.weight[: n * k].unsqueeze(0), flat

    def _encode_images(self, images: torch.Tensor):
        """encode_images plus the keypoints' (x, y) [B, n*K, 2] (None for grid tokens)."""
        b, n = images.shape[:2]
        if self.pretrained_points:
            flat = images.reshape(b * n, *images.shape[2:])
            return self.point_tokens(self.keypoints_of(flat).reshape(b, n, self.cfg.keypoints, 2))
        x = self._normalised(images.reshape(b * n, *images.shape[2:]))
        feat = self.input_proj(self.backbone(x))  # [B*n, d, h, w]
        if self.cfg.image_tokens == "keypoints":
            xy, pooled = self.keypoints(feat)  # [B*n, K, 2], [B*n, K, d]
            tokens = (pooled + self.keypoint_xy_proj(xy)).reshape(b, n * self.cfg.keypoints, -1)
            pos = self.keypoint_pos.weight[: n * self.cfg.keypoints].unsqueeze(0)
            return tokens, pos, xy.reshape(b, n * self.cfg.keypoints, 2)
        h, w = feat.shape[-2:]
        tokens = feat.flatten(2).transpose(1, 2).reshape(b, n * h * w, -1)
        pos = self._image_pos(h, w, tokens).repeat(1, n, 1)
        return tokens, pos, None

    def encode_style(self, state: torch.Tensor, actions: torch.Tensor, is_pad: torch.Tensor | None):
        b = state.shape[0]
        cls = self.cls_embed.weight.unsqueeze(0).expand(b, -1, -1)
        seq = torch.cat(
            [cls, self.encoder_state_proj(state).unsqueeze(1), self.encoder_action_proj(actions)], dim=1
        )
        mask = None
        if is_pad is not None:
            mask = torch.cat([torch.zeros(b, 2, dtype=torch.bool, device=state.device), is_pad.bool()], dim=1)
        out = self.style_encoder(seq, pos=self.style_pos[:, : seq.shape[1]], key_padding_mask=mask)
        mu, logvar = self.latent_proj(out[:, 0]).chunk(2, dim=-1)
        return mu, logvar

    def forward(
        self,
        images: torch.Tensor,
        state: torch.Tensor,
        actions: torch.Tensor | None = None,
        is_pad: torch.Tensor | None = None,
        return_aux: bool = False,
        oracle: torch.Tensor | None = None,
        image_points: torch.Tensor | None = None,
    ):
        """Returns (normalised actions [B, k, action_dim], mu, logvar); mu/logvar None without
        actions or with ``use_cvae`` off. ``return_aux`` appends the auxiliary head's output
        [B, aux_dim] (training only; needs a model built with ``aux_dim``). ``oracle``: the
        normalised oracle vector [B, oracle_dim], required by (and only by) a model built with
        ``oracle_dim``. ``image_points``: the pretrained encoder's cached points [B, n, K, 2] in
        place of ``images`` (``model.backbone.pretrain`` only; images may then be None)."""
        b = state.shape[0]
        if image_points is not None and not self.pretrained_points:
            raise ValueError("BiActModel: image_points are the cache of model.backbone.pretrain; this model "
                             "has no pretrained encoder")
        if self.oracle_dim:
            if oracle is None:
                raise ValueError(f"BiActModel: model.oracle_inputs={list(self.cfg.oracle_inputs)} needs the "
                                 f"oracle vector [B, {self.oracle_dim}], got none")
            if tuple(oracle.shape) != (b, self.oracle_dim):
                raise ValueError(f"BiActModel: oracle (model.oracle_inputs) has shape {list(oracle.shape)}, "
                                 f"expected [{b}, {self.oracle_dim}]")
        elif oracle is not None:
            raise ValueError("BiActModel: an oracle vector was given to a model without model.oracle_inputs")
        if self.state_mask is not None:  # model.state_channels: the left-out quantities read as their mean
            state = state * self.state_mask.to(state.dtype)
        if actions is not None and self.cfg.use_cvae:
            mu, logvar = self.encode_style(state, actions, is_pad)
            z = mu + torch.randn_like(mu) * (0.5 * logvar).exp() if self.training else mu
        else:
            mu = logvar = None
            z = torch.zeros(b, self.cfg.latent_dim, device=state.device, dtype=state.dtype)
        if image_points is not None:
            img_tokens, img_pos, _ = self.point_tokens(image_points)
        else:
            img_tokens, img_pos = self.encode_images(images)
        state_token = self.state_token(state)
        if self.oracle_dim:  # [z, state, oracle, images]; never dropped (state_dropout is the state's)
            src = torch.cat([self.latent_out_proj(z).unsqueeze(1), state_token.unsqueeze(1),
                             self.oracle_proj(oracle.to(z.dtype)).unsqueeze(1), img_tokens.to(z.dtype)], dim=1)
            pos = torch.cat([self.extra_pos_embed.weight.unsqueeze(0).to(img_pos.dtype),
                             self.oracle_pos.weight.unsqueeze(0).to(img_pos.dtype), img_pos], dim=1)
        else:
            src = torch.cat([self.latent_out_proj(z).unsqueeze(1), state_token.unsqueeze(1),
                             img_tokens.to(z.dtype)], dim=1)
            pos = torch.cat([self.extra_pos_embed.weight.unsqueeze(0).to(img_pos.dtype), img_pos], dim=1)
        memory = self.encoder(src, pos=pos)
        query_pos = self.query_embed.weight.unsqueeze(0).expand(b, -1, -1)
        hs = self.decoder(torch.zeros_like(query_pos), memory, pos=pos, query_pos=query_pos)
        out = (self.action_head(hs), mu, logvar)
        if return_aux:
            if self.aux_head is None:
                raise RuntimeError("BiActModel: return_aux needs a model built with aux_dim > 0")
            # per token (with its position, so the head knows which camera and cell or keypoint it
            # reads), averaged: the same head for any token count
            out = out + (self.aux_head(img_tokens + img_pos.to(img_tokens.dtype)).mean(1),)
        return out

    def state_token(self, state: torch.Tensor) -> torch.Tensor:
        """[B, 15] -> [B, d]: the projected state, or the learned no-state token where the state is
        left out (``state_input`` off) or dropped for this training sample (``state_dropout``)."""
        if not self.cfg.state_input:
            return self.no_state.to(state.dtype).expand(state.shape[0], -1)
        token = self.state_proj(state)
        if self.training and self.cfg.state_dropout > 0:  # no draw when off: defaults stay bit-identical
            drop = torch.rand(state.shape[0], 1, device=state.device) < self.cfg.state_dropout
            token = torch.where(drop, self.no_state.to(token.dtype).expand_as(token), token)
        return token

    def visual_features(self, images: torch.Tensor) -> torch.Tensor:
        """uint8 [B, n, 3, H, W] -> [B, F]: what the policy's encoder is given of the images, as one
        vector per sample (keypoint coordinates and features, or every grid token), for probes."""
        tokens, _, xy = self._encode_images(images)
        feats = [tokens.flatten(1)] if xy is None else [tokens.flatten(1), xy.flatten(1)]
        return torch.cat(feats, dim=1)


def masked_l1(pred: torch.Tensor, target: torch.Tensor, is_pad: torch.Tensor) -> torch.Tensor:
    """Mean absolute error over the un-padded elements only (padded steps carry no target)."""
    valid = (~is_pad.bool()).unsqueeze(-1).to(pred.dtype)
    denom = (valid.sum() * pred.shape[-1]).clamp_min(1.0)
    return ((pred - target).abs() * valid).sum() / denom


def weighted_masked_l1(pred: torch.Tensor, target: torch.Tensor, is_pad: torch.Tensor,
                       weights: torch.Tensor) -> torch.Tensor:
    """:func:`masked_l1` with a weight per action element ``weights`` [action_dim], divided by the
    weights' sum instead of the element count (equal weights give the plain mean)."""
    valid = (~is_pad.bool()).unsqueeze(-1).to(pred.dtype)
    denom = (valid.sum() * weights.sum()).clamp_min(1e-12)
    return ((pred - target).abs() * valid * weights).sum() / denom


TORQUE_CONTACT_CLIP = 3.0  # |z| past 3 SD counts as 3: one spike must not outweigh the batch


def contact_weights(target: torch.Tensor, base: torch.Tensor, torque: torch.Tensor, c: float) -> torch.Tensor:
    """Per-element loss weights [B, k, action_dim] for ``model.torque_contact_weight``: ``base``
    [action_dim] everywhere, times 1 + c*min(|target|, 3) on the torque elements (``torque`` a
    [action_dim] 0/1 mask); ``target`` is the normalised action, so |target| is how far a torque is
    from its mean in SDs, large at grip and contact."""
    boost = 1.0 + c * target.abs().clamp_max(TORQUE_CONTACT_CLIP) * torque
    return base * boost


def elementwise_masked_l1(pred: torch.Tensor, target: torch.Tensor, is_pad: torch.Tensor,
                          weights: torch.Tensor) -> torch.Tensor:
    """:func:`weighted_masked_l1` with a weight per element ``weights`` [B, k, action_dim]: the
    weighted mean over the un-padded elements."""
    valid = (~is_pad.bool()).unsqueeze(-1).to(pred.dtype)
    w = weights * valid
    return ((pred - target).abs() * w).sum() / w.sum().clamp_min(1e-12)


def kl_divergence(mu: torch.Tensor, logvar: torch.Tensor) -> torch.Tensor:
    """KL(N(mu, sigma^2) || N(0, 1)) summed over latent dims, mean over the batch (as ACT)."""
    return (-0.5 * (1 + logvar - mu.pow(2) - logvar.exp())).sum(-1).mean()
