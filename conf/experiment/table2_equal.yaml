# @package _global_
# The clean protocol: every demonstration trained (no validation split, nothing selected on
# training data), the same optimizer steps for every method, and the checkpoint fixed in advance
# (the last one; the primary endpoint). The same run is also evaluated at fixed earlier step counts
# (eval.curve_steps), so the budget curve -- success against optimizer steps -- costs one training
# run per method and seed. Each run records its steps and the epochs they amount to.
#   python -m dabi_exp.train -m experiment=table2_equal seed=0,1,2,3,4,5
# Sizes and their cost: docs/protocols.md (threads=1, 2 jobs on 2 cores: 2.3-3.75 CPU h per seed
# measured, docs/results/study/table2_equal/cost.csv).
defaults:
  - override /source: sim_study      # the calibrated sim: docs/results/calibration/README.md
  - override /model: bi_act_small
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
  # speed options the study runs with (seed-reproducible at a fixed thread count; see README)
  fused_optimizer: true   # AdamW's fused kernel: the optimizer step ~3x cheaper
  budget: steps
  max_steps: 16000         # from the calibration: fewer steps do not pick a displaced object
  val_check_interval: 1000
  log_every_n_steps: 10
  enable_progress_bar: false

eval:
  envs: 8                 # 8 trials in lock-step, one batched policy call per camera step
  checkpoint: last
  curve_steps: [8000, 16000]
  trials: 3               # 8 objects x 3 placements: spend on seeds, not trials
  max_seconds: 30
  stall_seconds: 15

threads: 1

hydra:
  launcher:
    n_jobs: 2             # one job per core, one torch thread each (threads=1)
  sweeper:
    params:
      augment: downsample,forward,dabi,noise,nearest,replay  # replay: the blind floor (no training)
  sweep:
    dir: outputs/sweeps/table2_equal/${now:%Y-%m-%d_%H-%M-%S}
