# The optimizer's learning rates throughout (ACT's choice); one schedule for every method.
name: constant
warmup_steps: 0
min_lr_ratio: 0.0
# exponential moving average of the weights (evaluated and checkpointed); null = off
ema_decay: null
