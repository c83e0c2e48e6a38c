# @package _global_
# The paper's likely protocol, done as ACT's training code does it when the augmented copies are
# fed to it as demonstrations: copies as episodes (data.split=copies, 80/20 over all copies),
# ACT's EpisodicDataset (one random frame per copy per epoch, last partial batch kept), a budget in
# epochs (so 10 copies get ~10x the optimizer steps of one), and the best-validation checkpoint.
# CAVEAT, in every table of it: the split is over copies. For the 10-copy methods best_val selects
# on time-shifted near-copies of training copies (the same 40 demonstrations); for downsample (one
# copy per demo) it holds out 8 whole demos, so downsample trains on 32 of the 40 (the results'
# training.demo_coverage and the table caption say so).
# Since the second study (docs/results/study/PLAN.md) it runs on the calibrated setting of a policy
# that sees (source=sim_seeing, model=bi_act_seeing at 48x64) with 72 fixed trials, and 300 epochs
# so that a 10-copy method gets the calibrated 12000 optimizer steps. The first study's version
# (sim_study, bi_act_small, 400 epochs, 24 trials): `git show 0a2ff90:conf/experiment/table2_act.yaml`.
#   python scripts/run_study.py table2_act --seeds 0 1 2 3 4 5 6 7 8 9 10 11
defaults:
  - override /source: sim_seeing     # the calibrated sim: docs/results/calibration/README.md
  - override /model: bi_act_seeing
  - override /trainer: cpu
  - override /schedule: constant     # ACT: constant learning rate, no EMA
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
  split: copies
  val_fraction: 0.2
  sampling: episodes

trainer:
  # speed options the study runs with (seed-reproducible at a fixed thread count; see README)
  fused_optimizer: true   # AdamW's fused kernel: the optimizer step ~3x cheaper
  budget: epochs
  # 40 demos: the 10-copy methods train 320 copies, 40 steps an epoch, 12000 steps (table2_equal's
  # budget); downsample's 32 copies get a tenth of that, as ACT's code would give them
  epochs: 300
  # ACT validates after every epoch: every method gets the same number of best-val chances
  val_check_interval: null
  check_val_every_n_epoch: 1
  limit_val_batches: null
  log_every_n_steps: 5
  enable_progress_bar: false

eval:
  envs: 8                 # 8 trials in lock-step, one batched policy call per camera step
  checkpoint: best_val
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
    dir: outputs/sweeps/table2_act/${now:%Y-%m-%d_%H-%M-%S}
