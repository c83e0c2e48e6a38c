# Lightning Trainer on CPU (trainer=cpu; the default). Keys are lightning.pytorch.Trainer arguments;
# train_policy adds callbacks (checkpoints, progress bar), the metrics.csv logger and default_root_dir.
_target_: lightning.pytorch.Trainer
accelerator: cpu
devices: 1
strategy: auto
precision: 32-true        # or bf16-mixed (autocast; 1.1-2x faster on recent CPUs)
budget: steps             # steps: stop at max_steps | epochs: stop after `epochs` passes over the method's data
max_steps: 2000           # contract key
epochs: null              # passes over the training set when budget=epochs (data.sampling says what one is)
max_epochs: null          # step-bounded; epochs of an augmented dataset are long
val_check_interval: 500   # validate every N training steps, across epoch boundaries ...
check_val_every_n_epoch: null  # ... (must be null for a step interval larger than an epoch)
limit_val_batches: 50     # bound validation cost on CPU
num_sanity_val_steps: 0
gradient_clip_val: 10.0   # ACT clips nothing; a guard against early spikes with beta = 10
log_every_n_steps: 10
enable_progress_bar: true
deterministic: false      # true: bit-reproducible on CPU (warn_only ops excepted), slightly slower
