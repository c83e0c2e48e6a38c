# Bi-ACT sized for CPU runs (model=bi_act_small; the default): same architecture and loss, a small
# CNN backbone, a narrower/shallower transformer and a shorter chunk. Sized to train at >= 5 it/s at
# batch 8, 2 cameras x 96x128 on 2 CPU cores (see benchmarks/train_throughput.py). None of these
# values come from the papers; lr is raised because the model is small and trained from scratch.
name: bi_act_small
# The policy class (a dabi_exp.policy.PolicyModule); the keys below are its config.
_target_: dabi_exp.policy.BiActLightningModule
chunk_size: 20            # 0.2 s at 100 Hz
action_stride: 1          # camera frames between the chunk's actions (s > 1: a k*s horizon, interpolated)
lr: 1.0e-4
weight_decay: 1.0e-4
kl_weight: 10.0
hidden_dim: 128
dim_feedforward: 512
enc_layers: 2
dec_layers: 1
style_enc_layers: 2
nheads: 8
dropout: 0.1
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
latent_dim: 32
state_dim: 15
action_dim: 15
backbone:
  name: small_cnn         # 4 stride-2 conv stages: 96x128 -> 6x8 tokens per camera
  channels: [32, 64, 96, 128]
  weights: null           # only for resnet18
  lr: 1.0e-4
  # a frozen self-supervised encoder (small_cnn + keypoints, image_shift 0): none | spatial_autoencoder
  pretrain: none
  pretrain_steps: 3000    # autoencoder steps (Adam), each of pretrain_batch frames per camera
  pretrain_batch: 64
  pretrain_lr: 1.0e-3
  pretrain_shift: 2       # px of random input shift while pretraining
