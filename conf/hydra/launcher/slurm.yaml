# A Slurm cluster through Hydra's submitit launcher: one GPU job per sweep point.
# Use with `hydra/launcher=slurm`, and set partition/account for your cluster, e.g.
#   hydra.launcher.partition=gpu hydra.launcher.account=myproj
defaults:
  - submitit_slurm

timeout_min: 720
# Preemption and time limits (README "Faults"): Slurm signals the job signal_delay_s seconds
# before its time limit (SIGUSR2, submitit's default); the job writes last.ckpt at the end of the
# running step (plus a validation in progress) or between evaluation trials, exits with status
# 75, and submitit requeues it: the requeued job resumes bit-exactly. Keep signal_delay_s above one
# training step + one validation + one checkpoint write (or one evaluation trial).
signal_delay_s: 300
# How many time-limit requeues a job may take before it is left failed (a preemption by the
# cluster, SIGTERM, is requeued by Slurm itself and does not count).
max_num_timeout: 20
nodes: 1
tasks_per_node: 1
gpus_per_node: 1
cpus_per_task: 8
mem_gb: 64
partition: ${oc.env:SLURM_PARTITION,null}
account: ${oc.env:SLURM_ACCOUNT,null}
submitit_folder: ${hydra.sweep.dir}/.submitit/%j
setup:
  - export DABI_CACHE=${cache_dir}
