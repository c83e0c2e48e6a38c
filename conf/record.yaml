# Config of `python -m dabi_exp.record`: the shared config, with its own log directory.
defaults:
  - config
  - _self_

hydra:
  run:
    dir: outputs/record/${now:%Y-%m-%d_%H-%M-%S}_${hydra:runtime.choices.source}
