# @package _global_
# The wipe task (task=wipe, source=sim_wipe) on calibrate_see's protocol and model: all 40 demos
# (5 patches x 8), model=bi_act_seeing with the placement head reading the patch's centre, 12000
# steps, warm-up + cosine, the last checkpoint, one thread per job, scored on 8 patches x 9
# placements = 72 trials (placements up to 1.2x the demos' range).
#   python -m dabi_exp.train -m experiment=wipe_see seed=0,1
#   python -m dabi_exp.train experiment=wipe_see augment=replay        # the blind-replay floor
defaults:
  - override /task: wipe
  - override /source: sim_wipe
  - override /model: bi_act_seeing
  - override /augment: downsample
  - override /trainer: cpu
  - override /schedule: warmup_cosine
  - override /hydra/launcher: local

model:
  chunk_size: 50
  lr: 2.0e-4
  backbone:
    lr: 2.0e-4
  aux_targets: [patch_xy]

data:
  val_fraction: 0.0
  sampling: frames

trainer:
  fused_optimizer: true
  budget: steps
  max_steps: 12000
  val_check_interval: 1000
  log_every_n_steps: 10
  enable_progress_bar: false

eval:
  envs: 8
  checkpoint: last
  curve_steps: []
  trials: 9               # 8 patches x 9 placements = 72 trials
  max_seconds: 25
  stall_seconds: 15

threads: 1

hydra:
  sweep:
    dir: outputs/sweeps/wipe_see/${now:%Y-%m-%d_%H-%M-%S}
