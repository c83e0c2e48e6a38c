"""Small helpers every layer uses: atomic writes, config value checks, instantiation targets, where the
configs are, torch threads per job, preemption signals and the provenance a result records."""
