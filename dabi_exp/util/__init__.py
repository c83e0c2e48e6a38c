"""Small helpers every layer uses: atomic writes, config value checks, instantiation targets, where the configs are."""
