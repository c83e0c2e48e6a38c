# A Slurm cluster through Hydra's submitit launcher: one GPU job per sweep point.
# Use with `hydra/launcher=slurm`, and set partition/account for your cluster, e.g.
#   hydra.launcher.partition=gpu hydra.launcher.account=myproj
# (CPU-only jobs: `hydra/launcher=slurm_cpu`, the same launcher without a GPU.)
defaults:
  - submitit_slurm

# dabi_exp's subclass of the plugin's launcher (dabi_exp/run/slurm_launcher.py): it submits only
# the jobs whose run dir lacks results, waits for requeued jobs, and names a job that ended
# without a result (cancelled, killed) in the sweep's table instead of losing the sweep.
_target_: hydra_plugins.dabi_exp_launcher.slurm.SlurmLauncher

timeout_min: 720
# Preemption and time limits (docs/running.md "On a Slurm cluster"): Slurm signals the job
# signal_delay_s seconds before its time limit (SIGUSR2, submitit's default); the job writes
# last.ckpt at the end of the running step (plus a validation in progress) or between evaluation
# trials, exits with status 75, and submitit requeues it: the requeued job resumes bit-exactly.
# Keep signal_delay_s above one training step + one validation + one checkpoint write (or one
# evaluation trial), plus up to 60 s: Slurm may send the signal that much early.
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
# Shell lines run before each job (e.g. `module load ...`). No DABI_CACHE line is needed: sbatch
# exports the submitting shell's environment (DABI_CACHE too) and starts the job in the submitting
# dir, so the job's cache_dir (${hydra:runtime.cwd}/outputs/cache by default) is the driver's.
setup: []
