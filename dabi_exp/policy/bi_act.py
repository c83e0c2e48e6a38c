"""Bi-ACT network: ACT's CVAE transformer over two cameras and the 15-dim follower state.

Shapes (B batch, n cameras, k chunk, d hidden):
- style encoder (training only): [CLS, state, a_1..a_k] (+ fixed 1-D sine positions, padded actions
  masked out) -> CLS output -> (mu, logvar) of the 32-d latent z; reparameterised when training,
  z = mu in eval with actions given, z = 0 when no actions are given (inference);
- encoder: [z token, state token, n*h*w image tokens] with learned embeddings for the first two
  and a 2-D sine embedding for the image tokens (same for every camera, as in ACT);
- decoder: k learned queries cross-attending the encoder memory -> k x 15 leader actions.
State and actions come in normalised; images come in as uint8 and are normalised here.
"""

from __future__ import annotations

import torch
from torch import nn

from .config import BiActConfig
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


class BiActModel(nn.Module):
    def __init__(self, cfg: BiActConfig, load_backbone_weights: bool = True) -> None:
        super().__init__()
        self.cfg = cfg
        d, k = cfg.hidden_dim, cfg.chunk_size
        self.backbone = build_backbone(cfg, load_weights=load_backbone_weights)
        self.input_proj = nn.Conv2d(self.backbone.out_channels, d, kernel_size=1)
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
        """uint8 [B, n, 3, H, W] -> tokens [B, n*h*w, d] and their positions [1, n*h*w, d]."""
        b, n = images.shape[:2]
        x = images.reshape(b * n, *images.shape[2:]).float().div_(255.0)
        x = (x - self.image_mean) / self.image_std
        if self.channels_last:
            x = x.contiguous(memory_format=torch.channels_last)
        feat = self.input_proj(self.backbone(x))  # [B*n, d, h, w]
        h, w = feat.shape[-2:]
        tokens = feat.flatten(2).transpose(1, 2).reshape(b, n * h * w, -1)
        pos = self._image_pos(h, w, tokens).repeat(1, n, 1)
        return tokens, pos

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
    ) -> tuple[torch.Tensor, torch.Tensor | None, torch.Tensor | None]:
        """Returns (normalised actions [B, k, action_dim], mu, logvar); mu/logvar None without actions."""
        b = state.shape[0]
        if actions is not None:
            mu, logvar = self.encode_style(state, actions, is_pad)
            z = mu + torch.randn_like(mu) * (0.5 * logvar).exp() if self.training else mu
        else:
            mu = logvar = None
            z = torch.zeros(b, self.cfg.latent_dim, device=state.device, dtype=state.dtype)
        img_tokens, img_pos = self.encode_images(images)
        src = torch.cat(
            [self.latent_out_proj(z).unsqueeze(1), self.state_proj(state).unsqueeze(1), img_tokens.to(z.dtype)],
            dim=1,
        )
        pos = torch.cat([self.extra_pos_embed.weight.unsqueeze(0).to(img_pos.dtype), img_pos], dim=1)
        memory = self.encoder(src, pos=pos)
        query_pos = self.query_embed.weight.unsqueeze(0).expand(b, -1, -1)
        hs = self.decoder(torch.zeros_like(query_pos), memory, pos=pos, query_pos=query_pos)
        return self.action_head(hs), mu, logvar


def masked_l1(pred: torch.Tensor, target: torch.Tensor, is_pad: torch.Tensor) -> torch.Tensor:
    """Mean absolute error over the un-padded elements only (padded steps carry no target)."""
    valid = (~is_pad.bool()).unsqueeze(-1).to(pred.dtype)
    denom = (valid.sum() * pred.shape[-1]).clamp_min(1.0)
    return ((pred - target).abs() * valid).sum() / denom


def kl_divergence(mu: torch.Tensor, logvar: torch.Tensor) -> torch.Tensor:
    """KL(N(mu, sigma^2) || N(0, 1)) summed over latent dims, mean over the batch (as ACT)."""
    return (-0.5 * (1 + logvar - mu.pow(2) - logvar.exp())).sum(-1).mean()
