# Config of `python -m dabi_exp.probe checkpoint=PATH [overrides]`: does a trained policy see?
# The checkpoint of a training run (<run>/checkpoints/*.ckpt, e.g. last.ckpt); probe.json is
# written beside it, in <run>/, and printed.
checkpoint: ???
# The demos to probe on; null = the run's own (its source config, recorded into the cache if
# needed).
recordings: null
# torch threads
threads: 1

hydra:
  run:
    dir: outputs/probe/${now:%Y-%m-%d_%H-%M-%S}
  job:
    chdir: false
