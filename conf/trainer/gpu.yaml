# One GPU (trainer=gpu).
_target_: lightning.pytorch.Trainer
accelerator: gpu
devices: 1
strategy: auto
precision: bf16-mixed     # 32-true for bit-comparable runs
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
benchmark: true           # cudnn autotune: fixed image size
