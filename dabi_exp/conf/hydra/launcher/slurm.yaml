# A Slurm cluster through Hydra's submitit launcher: one GPU job per sweep point.
# Use with `hydra/launcher=slurm`, and set partition/account for your cluster, e.g.
#   hydra.launcher.partition=gpu hydra.launcher.account=myproj
defaults:
  - submitit_slurm

timeout_min: 720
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
