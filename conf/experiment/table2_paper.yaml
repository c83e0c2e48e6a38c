# @package _global_
# The paper's sizes for a GPU: 360x640 cameras, model=bi_act (ResNet-18, d512, chunk 100),
# 5 demos, 8 objects x 5 trials. Give ImageNet weights with model.backbone.weights=PATH.
#   python -m dabi_exp.train -m experiment=table2_paper                         (one GPU)
#   python -m dabi_exp.train -m experiment=table2_paper hydra/launcher=slurm    (a Slurm cluster)
defaults:
  - override /model: bi_act
  - override /trainer: gpu

source:
  image: {height: 360, width: 640}

data:
  val_fraction: 0.0
  num_workers: 4

trainer:
  max_steps: 20000

eval:
  trials: 5
  max_seconds: 30
  device: cuda

hydra:
  sweeper:
    params:
      augment: downsample,forward,dabi,replay  # replay: the blind floor (no training)
  sweep:
    dir: outputs/sweeps/table2_paper/${now:%Y-%m-%d_%H-%M-%S}
