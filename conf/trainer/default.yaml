# Lightning Trainer settings every trainer choice starts from (trainer=cpu|gpu|ddp extend it with
# `defaults: [default]` and change only what differs). Keys are lightning.pytorch.Trainer
# arguments; train_policy adds callbacks (checkpoints, progress bar), the metrics.csv logger and
# default_root_dir.
_target_: lightning.pytorch.Trainer
accelerator: cpu
devices: 1
strategy: auto
# fp32. bf16-mixed (autocast) changes the numbers and pays only where the CPU has native bf16
# (AVX512-BF16 / AMX): on such a CPU (1 thread) 1.07x at table2_quick's shapes and 1.5x at the
# paper's (benchmarks/vs_lerobot.py), but about 11x SLOWER on an AVX2-only one
# (benchmarks/train_step.py prints it for this machine).
precision: 32-true
budget: steps             # steps: stop at max_steps | epochs: stop after `epochs` passes over the method's data
max_steps: 2000           # contract key
epochs: null              # passes over the training set when budget=epochs (data.sampling says what one is)
max_epochs: null          # step-bounded; epochs of an augmented dataset are long
val_check_interval: 500   # validate every N training steps, across epoch boundaries ...
check_val_every_n_epoch: null  # ... (must be null for a step interval larger than an epoch)
limit_val_batches: 50     # bound validation cost on CPU
num_sanity_val_steps: 0
# last.ckpt every N optimizer steps (a killed or preempted job resumes from there, bit-exactly);
# null = every trainer.val_check_interval steps. A validation's end always writes it too.
checkpoint_every_n_steps: null
gradient_clip_val: 10.0   # ACT clips nothing; a guard against early spikes with beta = 10
log_every_n_steps: 10
enable_progress_bar: true
progress_refresh_rate: 20 # redraw the bar every N steps (every step cost ~0.6 ms of a ~90 ms step)
# Speed options (train_policy's own keys, not Trainer arguments; see dabi_exp/policy/speed.py).
# Each changes float rounding, so a seed trains a different policy: off by default, which keeps
# earlier runs reproducible bit for bit. Measured with benchmarks/train_step.py (1 thread).
fused_optimizer: false    # AdamW's fused kernel: optimizer step ~3x cheaper (~1.1x per step here)
channels_last: false      # backbone convolutions in NHWC (~1.03x here)
compile: false            # torch.compile: 0.67x here (slower) after ~4 CPU-minutes of compiling
deterministic: false      # true: bit-reproducible on CPU (warn_only ops excepted), slightly slower
