# Config of `python -m dabi_exp.evaluate checkpoint=PATH`: rollouts of a trained policy.
defaults:
  - config
  - _self_

# The checkpoint to evaluate (required), e.g. outputs/runs/<run>/checkpoints/last.ckpt.
checkpoint: ???
# Where eval/results.json goes; null = the checkpoint's run dir (<run>/eval/).
out_dir: null
# Use the training run's source settings (scene, image size, rates) from its
# config_resolved.yaml when it exists, so the policy sees the frames it was trained on.
use_run_source: true

hydra:
  run:
    dir: outputs/evaluate/${now:%Y-%m-%d_%H-%M-%S}
