# @package _global_
# The paper's study on CPU-sized settings: 5 demos (one per trained object) at 96x128, bi_act_small,
# the full 8 objects x 5 trials of Table II for each method.
#   python -m dabi_exp.train -m experiment=table2_quick      (three methods, <= 60 min on 2 cores)
defaults:
  - override /model: bi_act_small
  - override /trainer: cpu
  - override /hydra/launcher: local

trainer:
  max_steps: 1500
  val_check_interval: 500

data:
  # 5 demos, one per trained object, as in the paper: train on all of them
  val_fraction: 0.0

eval:
  trials: 5
  max_seconds: 30
  # end a trial whose stages have not advanced for this long (a stuck policy never recovers)
  stall_seconds: 10

hydra:
  sweeper:
    params:
      augment: downsample,forward,dabi
  sweep:
    dir: outputs/sweeps/table2_quick/${now:%Y-%m-%d_%H-%M-%S}
