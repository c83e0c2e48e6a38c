# @package _global_
# Every stage of the pipeline for real, at toy size (tests and CI use it): record 2 demos at 48x64,
# train a tiny Bi-ACT for a few steps, roll it out for 2 objects x 1 trial, table it.
#   python -m dabi_exp.train -m experiment=table2_smoke      (three methods, <= 5 min on 2 cores)
defaults:
  - override /model: bi_act_small
  - override /trainer: cpu
  - override /hydra/launcher: local

source:
  objects: [foam_ball, red_bouncy]
  image: {height: 48, width: 64}

model:
  chunk_size: 10
  hidden_dim: 64
  dim_feedforward: 128
  enc_layers: 1
  style_enc_layers: 1
  nheads: 4
  backbone:
    channels: [16, 32, 32, 64]

trainer:
  max_steps: 40
  val_check_interval: 40
  limit_val_batches: 2
  log_every_n_steps: 5

data:
  val_fraction: 0.5

eval:
  objects: [foam_ball, bottle_cap]
  trials: 1
  max_seconds: 3

hydra:
  sweeper:
    params:
      augment: downsample,forward,dabi,replay  # replay: the blind floor (no training)
  sweep:
    dir: outputs/sweeps/table2_smoke/${now:%Y-%m-%d_%H-%M-%S}
