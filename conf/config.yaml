# Top-level config of every dabi-exp app. One concern per group; experiments in conf/experiment/.
defaults:
  - source: sim
  # what is evaluated and where: objects, stages, the rollout env (conf/task/<name>.yaml)
  - task: put_in_drawer
  - augment: dabi
  - window: default
  - model: bi_act_small
  - trainer: cpu
  # learning-rate schedule and weight averaging, one for every method (constant | warmup_cosine)
  - schedule: constant
  - eval: default
  - _self_
  # conf/experiment/<name>.yaml: versioned override files applied last (table2_smoke, ...)
  - experiment: null

# Training/evaluation seed. It never moves the demonstrations (source.seed does), so every job of
# a sweep trains on the same recordings.
seed: 0

# The augment choice's name: it labels results.json and every table column (a user's own
# augmenter's name flows in by itself).
method: ${hydra:runtime.choices.augment}

# Shared cache of generated recordings (keyed by a hash of the source config) and decoded frames.
cache_dir: ${oc.env:DABI_CACHE,${hydra:runtime.cwd}/outputs/cache}

# torch threads of this job; auto = the machine's cores shared by the launcher's parallel jobs.
threads: auto

# Processes that record sim demos when a job must generate them (auto = every core this job may
# use: the other jobs of a sweep wait for the recording anyway). The demos are the same for any
# count; 1 records in the job's own process.
record_workers: auto

# Lightning loggers beside the contract metrics.csv (always written): csv, tensorboard, wandb
# (offline), mlflow (file store), or a mapping with _target_; e.g. logger=[csv,tensorboard].
logger: [csv]

# A run dir that already holds a run (e.g. a rerun with the same hydra.sweep.dir): auto/true skip
# it when eval/results.json exists for this config, resume from its newest intact checkpoint
# otherwise, and refuse a dir whose config_resolved.yaml differs in what defines the experiment
# (naming the keys); false trains from scratch over it.
resume: auto

data:
  chunk_size: ${model.chunk_size}
  # Samples per optimiser step (per device under DDP): a data setting, whatever the policy.
  batch_size: 8
  # Units held out for validation; 0 trains on every demo.
  val_fraction: 0.2
  split_seed: 1234
  # The validation unit: `episodes` (whole recorded demos, never a frame of a training demo) or
  # `copies` (ACT fed the augmented copies as episodes: validation holds near-copies of training data,
  # or, for one copy per demo as downsample, whole demos training never sees).
  split: episodes
  # What one epoch draws: `frames` (every episode x copy x frame) or `episodes` (ACT's
  # EpisodicDataset: one random frame per episode x copy, last partial batch kept).
  sampling: frames
  # DataLoader workers; frames are memory-mapped so 0 is fast; forced to 0 inside daemonic
  # launcher workers, which may not have children.
  num_workers: 0

hydra:
  callbacks:
    # One multirun per sweep dir: a second one on the same hydra.sweep.dir refuses, naming the
    # first (wait_s: seconds to wait for it instead).
    sweep_lock:
      _target_: dabi_exp.run.sweep_lock.SweepLockCallback
      wait_s: 0
    # At the end of a multirun: table2.{md,csv,tex,png} at the sweep root.
    table2:
      _target_: dabi_exp.report.callback.Table2Callback
  run:
    dir: outputs/runs/${now:%Y-%m-%d_%H-%M-%S}_${hydra:runtime.choices.augment}_s${seed}
  sweep:
    dir: outputs/sweeps/${now:%Y-%m-%d_%H-%M-%S}
    subdir: ${hydra:runtime.choices.augment}_s${seed}_${hydra.job.num}
  job:
    chdir: false
