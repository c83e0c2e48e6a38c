# Bi-ACT, paper family (model=bi_act). Bi-ACT (Buamanee et al. 2024) does not publish its training
# hyperparameters; values marked [ACT] are ACT's published defaults (Zhao et al. 2023, ALOHA),
# taken as the assumption. [Bi-ACT] = stated in the Bi-ACT/DABI papers.
name: bi_act
# The policy class (a dabi_exp.policy.PolicyModule); the keys below are its config.
_target_: dabi_exp.policy.BiActLightningModule
chunk_size: 100           # [ACT] k; Bi-ACT's k is unpublished (assumption). Actions at camera rate (100 Hz).
action_stride: 1          # camera frames between the chunk's actions (s > 1: a k*s horizon, interpolated)
lr: 1.0e-5                # [ACT] transformer + heads
weight_decay: 1.0e-4      # [ACT] AdamW
kl_weight: 10.0           # [ACT] beta
hidden_dim: 512           # [ACT]
dim_feedforward: 3200     # [ACT]
enc_layers: 4             # [ACT]
dec_layers: 1             # [ACT] ACT configured 7 but its code used only the first decoder layer's output
style_enc_layers: 4       # [ACT] CVAE style-encoder depth = enc_layers
nheads: 8                 # [ACT]
dropout: 0.1              # [ACT]
state_noise: 0.0         # std of noise on the normalised state input while training (0 = off, as ACT)
# seeing options (docs/design.md; model=bi_act_seeing turns them on); these values are off
image_tokens: grid        # grid (a token per feature-map cell, as ACT) | keypoints (spatial softmax)
keypoints: 16             # per camera, with image_tokens=keypoints
image_shift: 0            # px of random shift of training images (0 = off)
state_dropout: 0.0        # share of training samples whose state token is replaced by a learned one
state_input: true         # false: no state token at all (images only)
state_channels: [angle, velocity, torque]  # follower quantities given; the others read as their mean
action_weights: {angle: 1.0, velocity: 1.0, torque: 1.0}  # L1 weight per leader quantity (equal = the plain mean)
torque_contact_weight: 0.0  # c: torque elements' L1 weight x (1 + c*min(|z|, 3)), z the normalised target (0 = off)
use_cvae: true            # false: no style encoder, z = 0, no KL
aux_targets: []           # meta.yaml labels a training-only head predicts from the visual tokens
aux_weight: 0.0           # its loss weight (0 = no head)
latent_dim: 32            # [ACT]
state_dim: 15             # [Bi-ACT] follower [angle x5, velocity x5, torque x5]
action_dim: 15            # [Bi-ACT] leader, same layout
backbone:
  name: resnet18          # [Bi-ACT] ResNet-18 (layer4 + 1x1 conv to hidden_dim), frozen batch norm
  # Local torchvision resnet18 state-dict file (e.g. resnet18-f37072fd.pth); null = random init.
  # ACT starts from ImageNet weights; nothing is downloaded here, so provide the file yourself.
  weights: null
  lr: 1.0e-5              # [ACT] lr_backbone
  # a frozen self-supervised encoder (small_cnn + keypoints, image_shift 0): none | spatial_autoencoder
  pretrain: none
  pretrain_steps: 3000    # autoencoder steps (Adam), each of pretrain_batch frames per camera
  pretrain_batch: 64
  pretrain_lr: 1.0e-3
  pretrain_shift: 2       # px of random input shift while pretraining
