"""ResNet-18 backbone with frozen batch norm, using torchvision's parameter names.

Written here because torchvision is not a dependency. The module tree mirrors
``torchvision.models.resnet18`` exactly (``conv1``, ``bn1``, ``layer1..4.{0,1}.conv1/bn1/conv2/bn2``,
``layer2..4.0.downsample.0/.1``) so a torchvision ``state_dict`` saved to a local file loads by
name. The classifier (``fc.weight``, ``fc.bias``; avgpool too) is not built: the policy uses the
layer4 feature map, so ``fc.*`` keys in a checkpoint are accepted and ignored. The backbone's own
state dict therefore holds torchvision's 122 keys minus those two = 120 keys.

Batch norm is frozen as in DETR/ACT (statistics and affine fixed; batches of 8 are too small to
estimate them). The frozen layer keeps torchvision's buffer names, ``num_batches_tracked``
included, so the key sets match one to one.
"""

from __future__ import annotations

from pathlib import Path

import torch
from torch import nn

RESNET18_OUT_CHANNELS = 512
# Keys of a torchvision ResNet-18 checkpoint that this backbone does not use.
IGNORED_TORCHVISION_KEYS = ("fc.weight", "fc.bias")


class FrozenBatchNorm2d(nn.Module):
    """BatchNorm2d with fixed statistics and affine parameters (all buffers, never trained)."""

    def __init__(self, num_features: int, eps: float = 1e-5) -> None:
        super().__init__()
        self.eps = eps
        self.register_buffer("weight", torch.ones(num_features))
        self.register_buffer("bias", torch.zeros(num_features))
        self.register_buffer("running_mean", torch.zeros(num_features))
        self.register_buffer("running_var", torch.ones(num_features))
        # Unused; kept so the key set equals torchvision's BatchNorm2d.
        self.register_buffer("num_batches_tracked", torch.tensor(0, dtype=torch.long))

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        scale = self.weight * torch.rsqrt(self.running_var + self.eps)
        shift = self.bias - self.running_mean * scale
        return x * scale.reshape(1, -1, 1, 1) + shift.reshape(1, -1, 1, 1)


def _conv3x3(cin: int, cout: int, stride: int = 1) -> nn.Conv2d:
    return nn.Conv2d(cin, cout, kernel_size=3, stride=stride, padding=1, bias=False)


class BasicBlock(nn.Module):
    def __init__(self, cin: int, cout: int, stride: int = 1) -> None:
        super().__init__()
        self.conv1 = _conv3x3(cin, cout, stride)
        self.bn1 = FrozenBatchNorm2d(cout)
        self.relu = nn.ReLU(inplace=True)
        self.conv2 = _conv3x3(cout, cout)
        self.bn2 = FrozenBatchNorm2d(cout)
        self.downsample: nn.Module | None = None
        if stride != 1 or cin != cout:
            self.downsample = nn.Sequential(
                nn.Conv2d(cin, cout, kernel_size=1, stride=stride, bias=False), FrozenBatchNorm2d(cout)
            )

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        identity = x if self.downsample is None else self.downsample(x)
        out = self.relu(self.bn1(self.conv1(x)))
        out = self.bn2(self.conv2(out))
        return self.relu(out + identity)


class ResNet18(nn.Module):
    """ResNet-18 trunk up to layer4: uint8-free, takes normalised float images [B,3,H,W]
    and returns the layer4 feature map [B, 512, ceil(H/32), ceil(W/32)]."""

    out_channels = RESNET18_OUT_CHANNELS

    def __init__(self) -> None:
        super().__init__()
        self.conv1 = nn.Conv2d(3, 64, kernel_size=7, stride=2, padding=3, bias=False)
        self.bn1 = FrozenBatchNorm2d(64)
        self.relu = nn.ReLU(inplace=True)
        self.maxpool = nn.MaxPool2d(kernel_size=3, stride=2, padding=1)
        self.layer1 = nn.Sequential(BasicBlock(64, 64), BasicBlock(64, 64))
        self.layer2 = nn.Sequential(BasicBlock(64, 128, 2), BasicBlock(128, 128))
        self.layer3 = nn.Sequential(BasicBlock(128, 256, 2), BasicBlock(256, 256))
        self.layer4 = nn.Sequential(BasicBlock(256, 512, 2), BasicBlock(512, 512))
        for m in self.modules():
            if isinstance(m, nn.Conv2d):  # torchvision's init, for training from scratch
                nn.init.kaiming_normal_(m.weight, mode="fan_out", nonlinearity="relu")

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        x = self.maxpool(self.relu(self.bn1(self.conv1(x))))
        return self.layer4(self.layer3(self.layer2(self.layer1(x))))

    def load_torchvision_weights(self, path: str | Path) -> None:
        """Load a torchvision-format ResNet-18 state dict from a local file.

        Accepts a bare state dict or one wrapped under ``state_dict``/``model``. ``fc.*`` keys are
        ignored. Raises ``FileNotFoundError`` for a missing file and ``ValueError`` for an
        unreadable file or missing/unexpected/mis-shaped keys (naming them).
        """
        path = Path(path).expanduser()
        if not path.is_file():
            raise FileNotFoundError(f"model.backbone.weights: no such file: {path}")
        try:
            state = torch.load(path, map_location="cpu", weights_only=True)
        except Exception as exc:
            raise ValueError(f"model.backbone.weights: cannot read {path} as a torch state dict: {exc}") from exc
        if isinstance(state, dict) and not any(isinstance(v, torch.Tensor) for v in state.values()):
            for wrapper in ("state_dict", "model"):
                if isinstance(state.get(wrapper), dict):
                    state = state[wrapper]
                    break
        if not isinstance(state, dict):
            raise ValueError(f"model.backbone.weights: {path} does not hold a state dict")  # noqa: TRY004
        state = {k.removeprefix("module."): v for k, v in state.items() if k not in IGNORED_TORCHVISION_KEYS}
        own = self.state_dict()
        missing = sorted(set(own) - set(state))
        unexpected = sorted(set(state) - set(own))
        if missing or unexpected:
            raise ValueError(
                f"model.backbone.weights: {path} is not a torchvision ResNet-18 state dict: "
                f"missing keys {missing[:8]}{'...' if len(missing) > 8 else ''}, "
                f"unexpected keys {unexpected[:8]}{'...' if len(unexpected) > 8 else ''}"
            )
        bad = [k for k, v in state.items() if tuple(v.shape) != tuple(own[k].shape)]
        if bad:
            raise ValueError(
                f"model.backbone.weights: shape mismatch in {path} for "
                + ", ".join(f"{k}: {tuple(state[k].shape)} vs {tuple(own[k].shape)}" for k in bad[:8])
            )
        self.load_state_dict(state, strict=True)
