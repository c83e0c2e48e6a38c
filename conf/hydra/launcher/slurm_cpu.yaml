# A Slurm cluster, CPU jobs: `hydra/launcher=slurm_cpu` (the slurm launcher, no GPU asked). Set the
# partition (and account) of your cluster, e.g.
#   hydra/launcher=slurm_cpu hydra.launcher.partition=cpu hydra.launcher.account=myproj
# (or SLURM_PARTITION / SLURM_ACCOUNT in the environment). scripts/local_slurm.sh runs a one-node
# cluster of 2 CPUs here; its tests ask 1 CPU and 1 GB a job.
defaults:
  - slurm

gpus_per_node: 0
# torch threads: threads=auto uses the CPUs Slurm gave the job (SLURM_CPUS_PER_TASK)
cpus_per_task: 4
mem_gb: 8
# the smoke and quick experiments' jobs end within hours on a CPU; a cut job is requeued anyway
timeout_min: 240
