# @package _global_
# Calibration of the seeing policy (augment=downsample only: the methods under study never run
# here): table2_equal's protocol (all 40 demos trained, 16000 steps, warm-up + cosine, last
# checkpoint, one thread per job) on the framed sim and model=bi_act_seeing, scored on a larger
# fixed evaluation set, 8 objects x 9 placements = 72 trials (budget curve at 8000 steps too).
#   python -m dabi_exp.train -m experiment=calibrate_see seed=0,1
# Runs and what they chose: docs/results/calibration/README.md.
defaults:
  - override /source: sim_framed
  - override /model: bi_act_seeing
  - override /augment: downsample
  - override /trainer: cpu
  - override /schedule: warmup_cosine
  - override /hydra/launcher: local

source:
  image: {height: 48, width: 64}

model:
  chunk_size: 50
  lr: 2.0e-4
  backbone:
    lr: 2.0e-4

data:
  val_fraction: 0.0
  sampling: frames

trainer:
  fused_optimizer: true
  budget: steps
  max_steps: 16000
  val_check_interval: 1000
  log_every_n_steps: 10
  enable_progress_bar: false

eval:
  envs: 8
  checkpoint: last
  curve_steps: [8000, 16000]
  trials: 9               # 8 objects x 9 placements = 72 trials
  max_seconds: 30
  stall_seconds: 15

threads: 1

hydra:
  sweep:
    dir: outputs/sweeps/calibrate_see/${now:%Y-%m-%d_%H-%M-%S}
