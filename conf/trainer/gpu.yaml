# One GPU (trainer=gpu): trainer/default.yaml with GPU-sized steps and validation.
defaults:
  - default
  - _self_

accelerator: gpu
precision: bf16-mixed     # 32-true for bit-comparable runs
max_steps: 20000          # contract key
val_check_interval: 1000
limit_val_batches: 200
log_every_n_steps: 50
benchmark: true           # cudnn autotune: fixed image size
