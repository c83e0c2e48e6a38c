# Several GPUs on one node (trainer=ddp): trainer/gpu.yaml's sizes on every visible GPU. Batch size
# is per device (data.batch_size); max_steps counts optimiser steps, each over devices x batch_size
# samples.
defaults:
  - default
  - _self_

accelerator: gpu
devices: -1               # all visible GPUs
num_nodes: 1
strategy: ddp             # Hydra apps are not re-launchable by ddp_spawn; ddp re-executes the command
precision: bf16-mixed
max_steps: 20000          # contract key
val_check_interval: 1000
limit_val_batches: 200
log_every_n_steps: 50
use_distributed_sampler: true
