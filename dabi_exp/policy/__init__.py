"""Bi-ACT policy: ACT's CVAE transformer for bilateral-control data, its Lightning training and
inference. Public API:

- ``train_policy(plan, datamodule, run_dir, resume=False) -> Path`` (``training.py``; ``plan``: a
  ``TrainingPlan``, ``TrainingPlan.from_cfg(cfg)``)
- ``load_policy(checkpoint_path, device="cpu") -> BiActPolicy``, ``TemporalEnsembler`` (``inference.py``)
- ``PolicyModule`` / ``ModelSpec`` (``plugin.py``): the seam a new policy plugs into (``model._target_``)
- ``BiActLightningModule``, ``BiActModel``, ``BiActConfig``, ``ResNet18``, ``SmallCNN``, ``Normalizer``
"""

from .bi_act import BiActModel, kl_divergence, masked_l1
from .config import BackboneConfig, BiActConfig
from .inference import BiActPolicy, InferencePolicy, TemporalEnsembler, load_policy
from .lightning_module import BiActLightningModule
from .normalizer import Normalizer
from .plugin import ModelSpec, PolicyModule
from .resnet import FrozenBatchNorm2d, ResNet18
from .small_cnn import SmallCNN
from .training import TrainingPlan, train_policy

__all__ = [
    "BackboneConfig", "BiActConfig", "BiActLightningModule", "BiActModel", "BiActPolicy", "FrozenBatchNorm2d",
    "InferencePolicy", "ModelSpec", "Normalizer", "PolicyModule", "ResNet18", "SmallCNN", "TemporalEnsembler", "kl_divergence", "load_policy", "masked_l1",
    "TrainingPlan",
    "train_policy",
]
