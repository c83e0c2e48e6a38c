# Linear warm-up, then cosine decay to min_lr_ratio x the base rate at the budget's last step
# (trainer.max_steps, or trainer.epochs x steps per epoch); one schedule for every method.
name: warmup_cosine
warmup_steps: 200
min_lr_ratio: 0.1
# exponential moving average of the weights (evaluated and checkpointed); null = off
ema_decay: null
