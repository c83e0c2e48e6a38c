"""``hydra/launcher=slurm`` and ``slurm_cpu`` name this class; it is
:class:`dabi_exp.run.slurm_launcher.SlurmLauncher`, registered where Hydra looks for plugins."""

try:  # the submitit plugin is an optional dependency (pip install -e ".[slurm]")
    from dabi_exp.run.slurm_launcher import SlurmLauncher as _SlurmLauncher
except ImportError:  # without it, no Slurm launcher: Hydra names the missing plugin when asked
    _SlurmLauncher = None

if _SlurmLauncher is not None:

    class SlurmLauncher(_SlurmLauncher):
        pass
