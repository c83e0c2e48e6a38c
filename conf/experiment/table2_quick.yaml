# @package _global_
# The paper's study on CPU-sized settings: 5 demos (one per trained object), two 48x64 cameras,
# bi_act_small, and the full 8 objects x 5 trials of Table II for each method.
#   python -m dabi_exp.train -m experiment=table2_quick      (three methods, <= 60 min on 2 cores)
# Sized from measurements on 2 cores: at 96x128 and 1500 steps no policy opened the drawer; at
# 48x64, chunk 50 and 8000 steps (~14 it/s on 2 threads) a DABI policy opened it in 4/4 trials.
defaults:
  - override /model: bi_act_small
  - override /trainer: cpu
  - override /hydra/launcher: local

source:
  image: {height: 48, width: 64}

model:
  chunk_size: 50          # 0.5 s of actions at 100 Hz: smoother ensembled references than 20
  lr: 2.0e-4
  backbone:
    lr: 2.0e-4

trainer:
  # speed options the study runs with (seed-reproducible at a fixed thread count; see README)
  fused_optimizer: true   # AdamW's fused kernel: the optimizer step ~3x cheaper
  max_steps: 8000
  val_check_interval: 2000

data:
  # 5 demos, one per trained object, as in the paper: train on all of them
  val_fraction: 0.0

eval:
  envs: 8                 # 8 trials in lock-step, one batched policy call per camera step
  trials: 5
  max_seconds: 30
  # end a trial whose stages have not advanced for this long (a stuck policy never recovers)
  stall_seconds: 15

hydra:
  launcher:
    n_jobs: 3             # the three methods at once; each job gets cores / 3 torch threads (>= 1)
  sweeper:
    params:
      augment: downsample,forward,dabi,replay  # replay: the blind floor (no training)
  sweep:
    dir: outputs/sweeps/table2_quick/${now:%Y-%m-%d_%H-%M-%S}
