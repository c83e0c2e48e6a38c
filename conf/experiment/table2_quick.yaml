# @package _global_
# The study at CPU size, on the calibrated sim of a policy that sees: the paper's baseline
# (downsample), DABI and the blind-replay floor, on 2 cores in under half an hour from a fresh
# clone (the README's command).
#   python -m dabi_exp.train -m experiment=table2_quick
# The setting is the calibration's (docs/results/calibration/README.md): source=sim_seeing (40
# demos, object +-3 cm at any yaw, the overhead view framed on the work area, the wrist camera on
# the palm), model=bi_act_seeing, warm-up + cosine; only the budget is cut to fit: 6000 optimizer
# steps instead of 12000, and 8 objects x 6 placements (48 trials) instead of 72.
# The table's test against blind replay (table2.md "Against the floor", floor_tests.csv): each
# trained method's 48 trials against replay's, one-sided Fisher exact, Holm over the two; the
# best method beats the floor on its own trials at p (Holm) < 0.05. 48 trials because 24 could
# not: at 24, 7/24 against 2/24 gave p = 0.068; at the 6000-step policy's ~29 % against replay's
# ~7 %, 48 trials give the better of two methods ~89 % power (simulated, Holm over 2), 24 ~59 %.
defaults:
  - override /source: sim_seeing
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
  val_fraction: 0.0       # every demo trained; the last checkpoint is evaluated
  sampling: frames

trainer:
  # speed options the study runs with (seed-reproducible at a fixed thread count; see README)
  fused_optimizer: true   # AdamW's fused kernel: the optimizer step ~3x cheaper
  budget: steps
  max_steps: 6000
  val_check_interval: 1000
  log_every_n_steps: 10

eval:
  envs: 8                 # 8 trials in lock-step, one batched policy call per camera step
  checkpoint: last
  trials: 6               # 8 objects x 6 placements, the same for every method
  # placements of its own: at placement_seed 0 the first 3 per object would be the 24 trials the
  # test's trial count was chosen after seeing (the study's 72 start with them too)
  placement_seed: 1
  max_seconds: 30
  # end a trial whose stages have not advanced for this long (a stuck policy never recovers)
  stall_seconds: 15

threads: 1

hydra:
  sweeper:
    params:
      augment: downsample,dabi,replay  # replay: the blind floor (no training)
  sweep:
    dir: outputs/sweeps/table2_quick/${now:%Y-%m-%d_%H-%M-%S}
