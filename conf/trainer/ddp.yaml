# Several GPUs on one node (trainer=ddp). Batch size is per device (model.batch_size);
# max_steps counts optimiser steps, each over devices x batch_size samples.
_target_: lightning.pytorch.Trainer
accelerator: gpu
devices: -1               # all visible GPUs
num_nodes: 1
strategy: ddp             # Hydra apps are not re-launchable by ddp_spawn; ddp re-executes the command
precision: bf16-mixed
budget: steps             # steps: stop at max_steps | epochs: stop after `epochs` passes over the method's data
max_steps: 20000          # contract key
epochs: null              # passes over the training set when budget=epochs (data.sampling says what one is)
max_epochs: null
val_check_interval: 1000
check_val_every_n_epoch: null
limit_val_batches: 200
num_sanity_val_steps: 0
gradient_clip_val: 10.0
log_every_n_steps: 50
enable_progress_bar: true
deterministic: false
use_distributed_sampler: true
