"""The run loop: the pipeline of one job (record -> train -> evaluate -> table), its process and state,
the sweep lock and the Slurm launcher. Helpers every layer uses (threads, preemption, provenance) live in
:mod:`dabi_exp.util`, below."""
