# @package _global_
# The clean protocol: every demonstration trained (no validation split, nothing selected on
# training data), the same optimizer steps for every method, and the checkpoint fixed in advance
# (the last one; the primary endpoint). Each run records its steps and the epochs they amount to.
# Since the second study (docs/results/study/PLAN.md) it runs on the calibrated setting of a policy
# that sees: source=sim_seeing, model=bi_act_seeing at 48x64, 12000 steps of warm-up + cosine, and
# 72 fixed trials (8 objects x 9 placements). The first study's version (sim_study, bi_act_small,
# 16000 steps, 24 trials, a budget curve): `git show 0a2ff90:conf/experiment/table2_equal.yaml`.
#   python scripts/run_study.py table2_equal --seeds 0 1 2 3 4 5 6 7 8 9 10 11
# Cost: about 0.54 CPU h a trained job, 72 trials included (threads=1; benchmarks/study_profile.py,
# docs/results/calibration/diagnostics/cost/). The second study's archive ran chunk_size 50 (0.69 CPU h).
defaults:
  - override /source: sim_seeing     # the calibrated sim: docs/results/calibration/README.md
  - override /model: bi_act_seeing
  - override /trainer: cpu
  - override /schedule: warmup_cosine
  - override /hydra/launcher: local

source:
  image: {height: 48, width: 64}

model:
  # the action grid (docs/results/calibration/diagnostics/): 30 actions 5 camera frames apart,
  # a 1.5 s horizon at 20 Hz interpolated to the cameras' 100 Hz; 44.4 % against the old
  # default's 29.2 % on the 72 fixed trials, at 0.54 CPU h a job instead of 0.69
  chunk_size: 30
  action_stride: 5
  lr: 2.0e-4
  backbone:
    lr: 2.0e-4

data:
  val_fraction: 0.0
  sampling: frames

trainer:
  # speed options the study runs with (seed-reproducible at a fixed thread count; see README)
  fused_optimizer: true   # AdamW's fused kernel: the optimizer step ~3x cheaper
  budget: steps
  max_steps: 12000         # the calibration's choice (docs/results/calibration/README.md)
  val_check_interval: 1000
  log_every_n_steps: 10
  enable_progress_bar: false

eval:
  envs: 8                 # 8 trials in lock-step, one batched policy call per camera step
  checkpoint: last
  curve_steps: []         # the endpoint only: a curve point costs another 72-trial evaluation
  trials: 9               # 8 objects x 9 placements = 72 trials
  max_seconds: 30
  stall_seconds: 15

threads: 1

hydra:
  sweeper:
    params:
      # the primary three first, then the blind floor (no training), then the noise control: a seed
      # run with --methods downsample forward dabi replay skips noise (PLAN.md: noise on 5 seeds)
      augment: downsample,forward,dabi,replay,noise
  sweep:
    dir: outputs/sweeps/table2_equal/${now:%Y-%m-%d_%H-%M-%S}
